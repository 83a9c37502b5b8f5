"""The biaxial test's driving (grainlink.material_tests.biaxial): axial
compression between the platens under a lateral stress held by two
servo-controlled frictionless side walls, the isotropic consolidation first;
the checks of the confinements and the Mohr–Coulomb summary of their peaks.
SI units; stresses compression positive."""

from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np

from grainlink import laws
from grainlink._core import InputError
from grainlink.material_drive import TestRun, _chunk, _drive, _post_peak, _simulation, _snapshot
from grainlink.material_platens import _platen_measure, _platens
from grainlink.material_quantities import Geometry, _param, edge_grains, mohr_coulomb
from grainlink.material_settings import TestSettings
from grainlink.materials import BondMaterial
from grainlink.sample import Platen, Sample
from grainlink.simulation import Simulation

#: Gain of the side walls' outer integral loop (per chunk, see _biaxial_test).
SERVO_INTEGRAL = 0.5


def _servo(sample: Sample, material: BondMaterial, settings: TestSettings, dt: float, speed: float) -> tuple[float, float]:
    """Gain (m/s per N) and largest speed (m/s) of the side walls' servo. A
    wall moving at v = g (F_target − F) changes its force by at most
    k_n n v dt in a step, n the grains on its side and k_n the contact's
    normal stiffness: g = fraction / (k_n n dt) makes the force approach its
    target without overshoot, by at most that fraction of the gap a step
    (PFC's servo rule). The default fraction 1 is that bound for a wall on
    fixed grains; the grains give way (the sample is in series with the
    contacts), so the loop's true gain is lower. Measured on a 1 003-disc
    lattice at σ3 = 1 MPa: 1.3% largest lateral error before the first crack
    at fraction 1, 2.0% at 0.5, no ringing of the axial stress (0.005 MPa).
    The largest speed: ten times the axial platen's."""
    contact = settings.contact_law or material.contact_law or laws.CundallStrack()
    kn = _param(contact, "normal_stiffness", "stiffness")
    left, right = edge_grains(sample)
    n = max(len(left), len(right), 1)
    return settings.servo_gain_fraction / (kn * n * dt), 10.0 * speed



def _biaxial_test(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, rate: float,
                  confining: float) -> TestRun:
    """One confinement of the biaxial test: compression between the platens
    with two side walls servo-controlled on ``confining`` (Pa)."""
    H, L = geometry.height, geometry.length
    speed = rate * H
    platens = _platens(geometry, speed)
    probe = _simulation(sample, material, settings, geometry, platens)
    gain, max_speed = _servo(sample, material, settings, probe.dt, speed)
    control = {"type": "force", "target": confining * H * L, "gain": gain, "max_speed": max_speed}
    platens += [Platen(point=(geometry.xmin, 0.0), normal=(1.0, 0.0), material=1, control=dict(control)),
                Platen(point=(geometry.xmax, 0.0), normal=(-1.0, 0.0), material=1, control=dict(control))]
    sim = _simulation(sample, material, settings, geometry, platens)
    origin = {"travel": 0.0, "lateral": 0.0}
    measure = _platen_measure("biaxial", sample, geometry, confining, origin)
    bias = [0.0, 0.0]

    def before(s: Simulation) -> None:
        # The engine's servo is proportional: a wall following the sample's
        # lateral expansion at v lags its target by v/g. An outer integral
        # loop, once a chunk, moves each wall's target by half its last
        # error: the lateral stress settles on the confining one.
        h = H + float(s.platen_displacements[1, 1])
        target = confining * h * L
        forces = s.platen_normal_forces
        for k in (0, 1):
            bias[k] += SERVO_INTEGRAL * (target - float(forces[2 + k]))
            s.set_platen_target(2 + k, target + bias[k])

    chunk = _chunk(sim, material, geometry, "biaxial")
    consolidation = None
    if confining > 0:
        # The isotropic state first: the upper platen comes down at the test's
        # speed until the axial stress reaches the confining one; the strains
        # are counted from there.
        rows, _ = _drive(sim, chunk, measure, lambda row, peak: "isotropic" if row["axial_stress_Pa"] >= confining
                         else ("strain limit" if row["axial_strain"] >= settings.max_strain else None), before)
        last = rows[-1]
        origin["travel"], origin["lateral"] = last["platen_displacement_m"], last["lateral_strain"]
        consolidation = {"steps": int(sim.step), "axial_stress_Pa": last["axial_stress_Pa"],
                         "lateral_stress_Pa": last["lateral_stress_Pa"], "travel_m": origin["travel"]}
    snaps: list[dict[str, Any]] | None = [] if settings.movie else None
    rows, reason = _drive(sim, chunk, measure, _post_peak(settings), before, snaps, _snapshot)
    return sim, rows, reason, snaps, {"chunk_steps": chunk, "consolidation": consolidation}


def confinements(confining: float | Iterable[float]) -> list[Any]:
    """The lateral stresses (Pa) of ``confining`` (a number or several),
    each finite, ≥ 0 and given once."""
    values = list(confining) if np.iterable(confining) and isinstance(confining, Iterable) else [confining]
    if not values:
        raise InputError("invalid confining: got no value, expected at least one lateral stress ≥ 0 (Pa)")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
            raise InputError(f"invalid confining: got {v!r}, expected a finite lateral stress ≥ 0 (Pa)")
    if len(set(values)) != len(values):
        raise InputError(f"invalid confining: got {values}, expected each lateral stress once")
    return values


def biaxial_summary(results: list[Any]) -> dict[str, Any]:
    """The summary of a biaxial test from its confinements' results: the
    peaks and their Mohr–Coulomb fit."""
    s3 = [r.summary["lateral_stress_at_peak_Pa"] for r in results]
    s1 = [r.summary["peak_stress_Pa"] for r in results]
    fit = mohr_coulomb(s3, s1)
    summary = {"test": "biaxial", **fit,
               "peaks": [{"confining_stress_Pa": r.summary["confining_stress_Pa"], "lateral_stress_Pa": a,
                          "axial_stress_Pa": b, "peak_deviator_Pa": r.summary["peak_deviator_Pa"]}
                         for r, a, b in zip(results, s3, s1)],
               "sample": results[0].summary["sample"], "grains": results[0].summary["grains"],
               "bonds": results[0].summary["bonds"], "settings": results[0].summary["settings"],
               "wall_time_s": sum(r.summary["wall_time_s"] for r in results)}
    return summary
