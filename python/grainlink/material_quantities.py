"""What the material tests measure and compute (grainlink.material_tests): the
sample's :class:`Geometry`, the wave speed and the quasi-static strain rate,
the inertial number, a crack's mode, the edge grains and the lateral strain,
the elastic constants at 50% of the peak, the Brazilian stress and the
Mohr–Coulomb fit. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from grainlink import laws
from grainlink._core import InputError
from grainlink.materials import BondMaterial
from grainlink.plots import dominant_term
from grainlink.material_settings import WAVE_TRANSITS
from grainlink.sample import Sample

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from grainlink.simulation import BondBroken

#: A grain is on the left (right) edge of a sample when its leftmost
#: (rightmost) point is within this fraction of the largest radius of the
#: sample's extent: the grains whose motion gives the lateral strain.
EDGE_FRACTION = 0.5


@dataclass(frozen=True)
class Geometry:
    """Extent of a sample (m): the bounding box of its discs; L the length."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    length: float
    r_max: float
    r_mean: float

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    @classmethod
    def of(cls, sample: Sample, length: float) -> "Geometry":
        p, r = sample.positions, sample.radii
        return cls(float(np.min(p[:, 0] - r)), float(np.max(p[:, 0] + r)), float(np.min(p[:, 1] - r)),
                   float(np.max(p[:, 1] + r)), float(length), float(r.max()), float(r.mean()))

    def to_dict(self) -> dict[str, Any]:
        return {"width_m": self.width, "height_m": self.height, "length_m": self.length,
                "largest_radius_m": self.r_max, "mean_radius_m": self.r_mean}


def _param(law: laws.Law, *names: str) -> float:
    d = law.to_dict()
    for n in names:
        if n in d:
            return float(d[n])
    raise InputError(f"invalid {law.family}: {law.type} has none of {', '.join(names)}, which the material tests need")


def wave_speed(material: BondMaterial, geometry: Geometry, stiffness: float) -> float:
    """Speed (m/s) of a wave along a chain of bonded discs of the mean radius
    R̄: c = 2R̄ √(Ψ/m̄), m̄ = ρπR̄²L (MODEL.md §1), Ψ the bond's normal
    stiffness (N/m): the long-wave limit of the chain's dispersion relation."""
    m = material.density * math.pi * geometry.r_mean**2 * geometry.length
    return 2.0 * geometry.r_mean * math.sqrt(stiffness / m)


def quasi_static_strain_rate(material: BondMaterial, geometry: Geometry, test: str) -> float:
    """The default strain rate (1/s): straining by one bond's traction
    rupture strain ε_r = f_n^r / (Ψ_n^t · 2R̄) takes :data:`WAVE_TRANSITS`
    transits of a wave over the loaded length H (the height; the diameter of
    a Brazilian disc), ε̇ = ε_r c / (N H), c the wave speed of the stiffness
    the test mostly loads (compression; traction for the tension test)."""
    tensile = _param(material.bond_law, "tensile_stiffness")
    stiff = tensile if test == "tension" else _param(material.bond_law, "compressive_stiffness", "tensile_stiffness")
    strength = _param(material.criterion, "tensile_strength")
    eps_r = strength / (tensile * 2.0 * geometry.r_mean)
    c = wave_speed(material, geometry, stiff)
    return eps_r * c / (WAVE_TRANSITS * geometry.height)


def inertial_number(strain_rate: float, geometry: Geometry, density: float, stress: float) -> float:
    """Inertial number I = ε̇ d̄ √(ρ/σ) (GDR MiDi 2004), d̄ the mean diameter,
    σ the peak stress magnitude: I < 1e-3 is the quasi-static regime."""
    return float(strain_rate * 2.0 * geometry.r_mean * math.sqrt(density / abs(stress))) if stress else float("nan")


def crack_mode(event: BondBroken) -> str:
    """The mode of a broken bond: the term of the rupture criterion that was
    largest at rupture (paraboloid, MODEL.md Eq. 5: f_n/f_n^r for
    ``traction``, (f_t/f_t^r)² for ``shear``, (M/M^r)² for ``moment``)."""
    return dominant_term(event.terms)


def mohr_coulomb(sigma3: ArrayLike, sigma1: ArrayLike) -> dict[str, Any]:
    """Cohesion c (Pa) and friction angle φ (deg) of the Mohr–Coulomb line
    through peak stresses (σ3, σ1), compression positive: a least-squares
    line σ1 = a σ3 + b, a = (1 + sin φ)/(1 − sin φ), b = 2c cos φ/(1 − sin φ)."""
    s3, s1 = np.asarray(sigma3, float), np.asarray(sigma1, float)
    if len(np.unique(s3)) < 2:
        return {"cohesion_Pa": None, "friction_angle_deg": None}
    a, b = np.polyfit(s3, s1, 1)
    sin_phi = (a - 1.0) / (a + 1.0)
    if not -1 < sin_phi < 1:
        return {"cohesion_Pa": None, "friction_angle_deg": None}
    phi = math.asin(sin_phi)
    return {"cohesion_Pa": float(b * (1 - sin_phi) / (2 * math.cos(phi))), "friction_angle_deg": math.degrees(phi)}


def edge_grains(sample: Sample) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the grains on the sample's left and right edges (see
    :data:`EDGE_FRACTION`): the lateral strain is the change of the distance
    between their mean abscissae."""
    p, r = sample.positions, sample.radii
    tol = EDGE_FRACTION * float(r.max())
    left = np.flatnonzero(p[:, 0] - r <= float(np.min(p[:, 0] - r)) + tol)
    right = np.flatnonzero(p[:, 0] + r >= float(np.max(p[:, 0] + r)) - tol)
    return left, right


def lateral_strain_of(u_x: np.ndarray, left: np.ndarray, right: np.ndarray, width: float) -> float:
    """Widening of the sample (its edges' mean displacements, m) over its width."""
    return float((np.mean(u_x[right]) - np.mean(u_x[left])) / width)


def elastic_constants(curve: dict[str, Any], strength: np.ndarray, peak_index: int) -> dict[str, Any]:
    """Young's modulus, the tangent of the stress–strain curve at 50% of the
    peak (ISRM): the least-squares slope of ``strength`` (the axial stress;
    the deviator σ1 − σ3 for biaxial) against the axial strain over the points
    before the peak where it lies within 40–60% of its peak; Poisson's ratio
    ν = −dε_lat/dε_ax over the same points."""
    s, e, lat = np.asarray(strength), curve["axial_strain"], curve["lateral_strain"]
    peak = s[peak_index]
    sel = (np.arange(len(s)) <= peak_index) & (s >= 0.4 * peak) & (s <= 0.6 * peak)
    if sel.sum() < 3 or not peak > 0:
        return {"youngs_modulus_Pa": None, "poisson_ratio": None}
    E = float(np.polyfit(e[sel], s[sel], 1)[0])
    nu = float(-np.polyfit(e[sel], lat[sel], 1)[0]) if np.all(np.isfinite(lat[sel])) else None
    return {"youngs_modulus_Pa": E, "poisson_ratio": nu}


def brazilian_stress(force: float, diameter: float, length: float) -> float:
    """Indirect tensile stress of a disc under diametral force F (N):
    σ_t = 2F/(π D L) (ISRM 1978), D the diameter and L the length (m)."""
    return 2.0 * force / (math.pi * diameter * length)
