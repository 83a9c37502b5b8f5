"""Calibration of a bond material from measured doublet curves.

``DIR/traction/``, ``DIR/compression/``, ``DIR/shear/``, ``DIR/torque/``
each hold one CSV per trial, with the columns of ``grainlink doublet``'s
``curve.csv`` (``displacement_m,force_N``; ``rotation_rad,moment_Nm`` for
torque). For each trial: the threshold is the peak of the curve filtered by
a running median of three points (one noisy sample does not make a peak)
when the curve breaks (falls below half its peak afterwards), else none; the elastic slope is a
Theil–Sen (median of pairwise slopes, robust to noise and outliers) fit of the
loading branch between 20% and 80% of the peak, which leaves out the toe of
the first contact and the rounding before the peak. Trials are averaged, with
their standard deviation. Bad files are skipped with a message naming them;
a test type with no usable trial is an error."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from scipy import stats

from grainlink import laws
from grainlink._core import InputError
from grainlink.materials import BondMaterial

TESTS = ("traction", "compression", "shear", "torque")
COLUMNS = {"traction": ("displacement_m", "force_N"), "compression": ("displacement_m", "force_N"),
           "shear": ("displacement_m", "force_N"), "torque": ("rotation_rad", "moment_Nm")}
#: The loading branch fitted for the slope, as fractions of the peak load.
FIT_WINDOW = (0.2, 0.8)
#: A trial broke if, after its peak, the load falls below this fraction of it.
BROKE_BELOW = 0.5
MIN_POINTS = 10


class TrialError(ValueError):
    """A trial file that cannot be used; the message says why."""


@dataclass
class Trial:
    path: Path
    x: np.ndarray
    y: np.ndarray
    slope: float
    threshold: float | None
    fit_range: tuple[float, float]
    intercept: float


@dataclass
class TestFit:
    test: str
    trials: list[Trial]
    skipped: list[tuple[Path, str]] = field(default_factory=list)

    def stats(self) -> dict[str, Any]:
        k = np.array([t.slope for t in self.trials])
        th = [t.threshold for t in self.trials if t.threshold is not None]

        def std(a: np.ndarray) -> float:
            return float(np.std(a, ddof=1)) if len(a) > 1 else 0.0
        return {
            "stiffness": float(np.mean(k)),
            "stiffness_std": std(k),
            "threshold": float(np.mean(th)) if th else None,
            "threshold_std": std(np.array(th)) if th else None,
            "trials": len(self.trials),
            "broken_trials": len(th),
            "skipped": [{"file": str(p), "reason": r} for p, r in self.skipped],
        }


def read_trial(path: Path, test: str) -> tuple[np.ndarray, np.ndarray]:
    """Reads one trial CSV; raises TrialError with the line and the problem."""
    expected = list(COLUMNS[test])
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise TrialError(f"cannot be read ({e})") from None
    if not rows:
        raise TrialError("is empty")
    header = [h.strip() for h in rows[0]]
    if header[:2] != expected:
        raise TrialError(f"has columns {header}, expected {expected}")
    data = []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            x, y = float(row[0]), float(row[1])
        except (ValueError, IndexError):
            raise TrialError(f"line {n}: {row!r} is not two numbers") from None
        if not (np.isfinite(x) and np.isfinite(y)):
            raise TrialError(f"line {n}: non-finite value {row!r}")
        data.append((x, y))
    if len(data) < MIN_POINTS:
        raise TrialError(f"has {len(data)} data rows, expected at least {MIN_POINTS}")
    a = np.array(data)
    return a[:, 0], a[:, 1]


def running_median3(y: np.ndarray) -> np.ndarray:
    """Median of each point and its two neighbours (the ends keep their value)."""
    out = y.astype(float).copy()
    if len(y) >= 3:
        out[1:-1] = np.median(np.stack([y[:-2], y[1:-1], y[2:]]), axis=0)
    return out


def fit_trial(path: Path, x: np.ndarray, y: np.ndarray) -> Trial:
    """Slope and threshold of one trial (see the module doc)."""
    if np.any(np.diff(x) < 0):
        order = np.argsort(x, kind="stable")
        x, y = x[order], y[order]
    smooth = running_median3(y)
    ip = int(np.argmax(smooth))
    peak = float(smooth[ip])
    if peak <= 0:
        raise TrialError("never loads: its largest load is ≤ 0")
    broke = bool(ip < len(y) - 1 and np.min(y[ip:]) < BROKE_BELOW * peak)
    lo, hi = FIT_WINDOW
    sel = (np.arange(len(y)) <= ip) & (y >= lo * peak) & (y <= hi * peak)
    if sel.sum() < 5:
        raise TrialError(f"has {int(sel.sum())} points on its loading branch between {lo:.0%} and {hi:.0%} of the peak, expected at least 5")
    res = stats.theilslopes(y[sel], x[sel])
    if not res.slope > 0:
        raise TrialError(f"loading branch has a slope {res.slope:g} ≤ 0")
    return Trial(path, x, y, float(res.slope), peak if broke else None, (float(x[sel][0]), float(x[sel][-1])), float(res.intercept))


def fit_test(folder: Path, test: str, warn: Callable[[str], None] = print) -> TestFit:
    if not folder.is_dir():
        raise InputError(f"invalid measurements: folder {folder} is missing (expected one CSV per {test} trial)")
    files = sorted(folder.glob("*.csv"))
    fit = TestFit(test, [])
    for p in files:
        try:
            x, y = read_trial(p, test)
            fit.trials.append(fit_trial(p, x, y))
        except TrialError as e:
            fit.skipped.append((p, str(e)))
            warn(f"warning: skipped {p}: {e}")
    if not fit.trials:
        raise InputError(f"invalid measurements: no usable {test} trial in {folder} ({len(files)} CSV files"
                         + (f"; {fit.skipped[0][0].name} {fit.skipped[0][1]}" if fit.skipped else "") + ")")
    return fit


def calibrate(folder: str | Path, warn: Callable[[str], None] = print) -> tuple[BondMaterial, dict[str, Any], dict[str, TestFit]]:
    """Fits the four test types; returns the material (linear elastic-brittle
    law with the four slopes, paraboloid with the three thresholds), the
    calibration table and the fits."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"invalid measurements folder: {folder} does not exist")
    fits = {t: fit_test(folder / t, t, warn) for t in TESTS}
    table = {t: f.stats() for t, f in fits.items()}
    for t in ("traction", "shear", "torque"):
        if table[t]["threshold"] is None:
            raise InputError(f"invalid measurements: no {t} trial broke (its load never fell below "
                             f"{BROKE_BELOW:.0%} of its peak), so its threshold is unknown")
    for t, row in table.items():
        for key in ("stiffness", "threshold"):
            v = row[key]
            if v is not None and not (np.isfinite(v) and v > 0):
                raise InputError(f"invalid measurements: the {t} trials give a {key} of {v!r}, expected a finite value > 0 "
                                 "(loads or displacements too large to fit in floating point? check the units: N and m)")
    material = BondMaterial(
        bond_law=laws.LinearElasticBrittle(
            tensile_stiffness=table["traction"]["stiffness"],
            compressive_stiffness=table["compression"]["stiffness"],
            shear_stiffness=table["shear"]["stiffness"],
            rotational_stiffness=table["torque"]["stiffness"],
        ),
        criterion=laws.Paraboloid(
            tensile_strength=table["traction"]["threshold"],
            shear_strength=table["shear"]["threshold"],
            moment_strength=table["torque"]["threshold"],
        ),
    )
    return material, table, fits


def synthetic_trials(folder: str | Path, material: BondMaterial | None = None, trials: int = 10, scatter: float = 0.05,
                     noise: float = 0.003, toe: float = 0.05, tail: bool = True, seed: int = 0) -> dict[str, Any]:
    """Writes synthetic measured curves of known parameters (for tests and
    the docs): each trial's slope and threshold scattered by ``scatter``
    (relative, normal), additive noise of ``noise`` × threshold, a toe (a
    soft quadratic start over ``toe`` of the threshold displacement), a
    ductile tail after the peak, and a different length per trial. Returns
    each trial's true parameters {test: [(slope, threshold or None), ...]}."""
    from grainlink.io import write_csv

    material = material or BondMaterial()
    b, c = material.bond_law.to_dict(), material.criterion.to_dict()
    truth = {
        "traction": (b["tensile_stiffness"], c["tensile_strength"]),
        "compression": (b["compressive_stiffness"], None),
        "shear": (b["shear_stiffness"], c["shear_strength"]),
        "torque": (b["rotational_stiffness"], c["moment_strength"]),
    }
    rng = np.random.default_rng(seed)
    folder = Path(folder)
    drawn: dict[str, list[Any]] = {}
    for test, (k, f_r) in truth.items():
        drawn[test] = []
        for n in range(trials):
            kk = k * (1 + scatter * rng.standard_normal())
            ref = f_r if f_r is not None else c["tensile_strength"] * 5
            fr = ref * (1 + scatter * rng.standard_normal()) if f_r is not None else None
            drawn[test].append((kk, fr))
            u_r = (fr if fr is not None else ref) / kk
            toe_u = toe * u_r
            points = int(rng.integers(150, 400))
            u = np.linspace(0, u_r + toe_u, points)
            # Toe: the machine takes up slack, load ∝ u² until toe_u, then the linear branch (continuous slope).
            y = np.where(u < 2 * toe_u, kk * u * u / (4 * toe_u), kk * (u - toe_u))
            if fr is not None and tail:
                u_tail = np.linspace(u[-1], u[-1] + 0.5 * u_r, int(rng.integers(20, 80)))[1:]
                y_tail = fr * np.exp(-(u_tail - u[-1]) / (0.1 * u_r))
                u, y = np.concatenate([u, u_tail]), np.concatenate([y, y_tail])
            elif fr is not None:
                u, y = np.append(u, u[-1] * 1.001), np.append(y, 0.0)
            y = y + noise * ref * rng.standard_normal(len(y))
            write_csv(folder / test / f"trial{n + 1:02d}.csv", COLUMNS[test], zip(u.tolist(), y.tolist()))
    return drawn
