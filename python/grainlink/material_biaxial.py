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

#: The side walls' rate limit: a wall's correction (its speed relative to
#: the grains it touches) moves it at most this fraction of the mean overlap
#: at target of the grains on its side in one step, and so fast it comes to
#: the sample while it touches nothing.
SERVO_STEP_FRACTION = 0.25


def side_wall_control(sample: Sample, material: BondMaterial, settings: TestSettings, dt: float, speed: float,
                      target: float) -> dict[str, object]:
    """The control of a side wall holding ``target`` (N): the engine's
    contact servo (``{"type": "contact_servo"}``, crates/grainlink
    boundary): each step the wall moves with the grains it touches (their
    mean speed along its normal) and closes ``settings.servo_gain_fraction``
    of its force's gap to the target, its gain 1/(K dt) set from K = k_n ×
    its contacts that step. The wall so follows the sample's widening
    without lag, through the crack bursts and the post-peak, where a fixed
    proportional gain lags by v/g; on grains that do not move the gap shrinks
    by (1 − fraction) a step without overshoot (the engine's test
    contact_servo.rs). Its rate limit (m/s): SERVO_STEP_FRACTION of the mean
    overlap at target δ̄ = target / (n k_n) a step, n the grains on a side,
    at least ten times the axial platen's ``speed`` (a confinement of 0)."""
    contact = settings.contact_law or material.contact_law or laws.CundallStrack()
    kn = _param(contact, "normal_stiffness", "stiffness")
    left, right = edge_grains(sample)
    overlap = target / (kn * max(len(left), len(right), 1))
    max_speed = max(SERVO_STEP_FRACTION * overlap / dt, 10.0 * speed)
    return {"type": "contact_servo", "target": target, "fraction": settings.servo_gain_fraction, "max_speed": max_speed}


def _biaxial_test(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, rate: float,
                  confining: float) -> TestRun:
    """One confinement of the biaxial test: compression between the platens
    with two side walls servo-controlled on ``confining`` (Pa)."""
    H, L = geometry.height, geometry.length
    speed = rate * H
    platens = _platens(geometry, speed)
    probe = _simulation(sample, material, settings, geometry, platens)
    control = side_wall_control(sample, material, settings, probe.dt, speed, confining * H * L)
    platens += [Platen(point=(geometry.xmin, 0.0), normal=(1.0, 0.0), material=1, control=dict(control)),
                Platen(point=(geometry.xmax, 0.0), normal=(-1.0, 0.0), material=1, control=dict(control))]
    sim = _simulation(sample, material, settings, geometry, platens)
    origin = {"travel": 0.0, "lateral": 0.0}
    measure = _platen_measure("biaxial", sample, geometry, confining, origin)

    def before(s: Simulation) -> None:
        # The walls' target follows the sample's height h: σ3 h L.
        target = confining * (H + float(s.platen_displacements[1, 1])) * L
        for k in (2, 3):
            s.set_platen_target(k, target)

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
