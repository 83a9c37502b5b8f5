"""Heterogeneous bonds: per-bond strength (and stiffness) factors drawn from a distribution.

A bond's strength factor k (dimensionless, > 0) multiplies every strength of
its rupture criterion (for the paraboloid of Eq. (5): f_n^r, f_t^r and M_γ^r
of that bond all × k; the engine evaluates the criterion on the loads × 1/k,
the same thing, see ``rupture::StrengthScaled``). Uniform bonds (k = 1, the
paper's) are the default and run the engine's code without factors. A bond's
stiffness factor c multiplies its law's loads at the same displacements (and
its elastic energy): Eq. (4) is linear in its stiffnesses; the brittle law
only (the softening law's fracture energy makes it non-linear in them), and
the time step is set from the stiffer bonds.

The factors come either from the bonds CSV (optional ``strength_factor`` and
``stiffness_factor`` columns, one value a bond) or from the scenario's ``[dispersion]`` table, drawn
once when the sample is built, from ``scenario.seed``:

- ``weibull`` with modulus m: k = W / Γ(1 + 1/m), W ~ Weibull(m, scale 1)
  (P(W ≤ w) = 1 − exp(−w^m)), so that the mean factor is 1: the mean bond
  strength is the criterion's value and only its scatter changes (cv ≈ 1.2/m).
- ``normal`` with coefficient of variation cv in (0, 1]: k = 1 + cv Z,
  Z ~ N(0, 1), truncated positive (a draw k ≤ 0 is drawn again).

Draws are made in increasing bond id order with numpy's Generator seeded by
(scenario.seed, 1) for strengths, (scenario.seed, 2) for stiffnesses: the same seed and sample give the same factors, and a
bond's factor does not depend on the order of the CSV's rows. Docs:
docs/material-tests.md (Bond dispersion).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from grainlink._core import InputError

if TYPE_CHECKING:
    from grainlink.sample import Sample

#: The CSV column of the bonds file that holds each bond's strength factor.
STRENGTH_COLUMN = "strength_factor"
#: ... and the one of each bond's stiffness factor.
STIFFNESS_COLUMN = "stiffness_factor"
#: The streams of numpy's SeedSequence (with scenario.seed) the factors are drawn from.
STRENGTH_STREAM, STIFFNESS_STREAM = 1, 2


class Distribution(BaseModel):
    """A distribution of factors of mean 1 (normal: before truncation)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    distribution: Literal["weibull", "normal"] = Field(
        ..., description="'weibull' (with modulus) or 'normal' (with cv, truncated positive); mean factor 1.")
    modulus: Optional[float] = Field(None, gt=0, description="weibull: the Weibull modulus m (> 0, finite); cv ≈ 1.2/m.")
    cv: Optional[float] = Field(None, gt=0, le=1, description="normal: coefficient of variation, in (0, 1].")

    @model_validator(mode="after")
    def _parameters(self) -> Distribution:
        need, other = ("modulus", "cv") if self.distribution == "weibull" else ("cv", "modulus")
        if getattr(self, need) is None:
            raise ValueError(f"distribution {self.distribution!r} needs {need}")
        if getattr(self, other) is not None:
            raise ValueError(f"{other} is not a parameter of distribution {self.distribution!r} (it takes {need})")
        return self


class DispersionSection(BaseModel):
    """``[dispersion]``: per-bond strength (and stiffness) factors drawn when the sample is built."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    strength: Optional[Distribution] = Field(None, description="Distribution of each bond's strength factor (× every strength of the criterion).")
    stiffness: Optional[Distribution] = Field(None, description="Distribution of each bond's stiffness factor (× its law's loads; "
                                                                "bond_law linear_elastic_brittle only).")

    @model_validator(mode="after")
    def _something(self) -> DispersionSection:
        if self.strength is None and self.stiffness is None:
            raise ValueError("give strength, stiffness or both (an empty [dispersion] table draws nothing)")
        return self


def weibull_mean(modulus: float) -> float:
    """Mean of a Weibull distribution of modulus m and scale 1: Γ(1 + 1/m)."""
    return math.gamma(1.0 + 1.0 / modulus)


def draw_factors(d: Distribution, count: int, seed: int, stream: int = STRENGTH_STREAM) -> np.ndarray:
    """``count`` factors of mean 1 from ``d`` (see the module's docstring),
    every one finite and > 0, deterministic from ``seed`` and ``stream``."""
    rng = np.random.default_rng([seed, stream])

    def one(n: int) -> np.ndarray:
        if d.distribution == "weibull":
            assert d.modulus is not None  # the validator requires it
            weibull: np.ndarray = rng.weibull(d.modulus, n) / weibull_mean(d.modulus)
            return weibull
        assert d.cv is not None  # the validator requires it
        return 1.0 + d.cv * rng.standard_normal(n)

    k = one(count)
    bad = ~(k > 0)
    while bad.any():  # the truncation (and a Weibull draw of exactly 0)
        k[bad] = one(int(bad.sum()))
        bad = ~(k > 0)
    return k


def apply(section: DispersionSection | None, sample: Sample, seed: int, bond_law: str) -> None:
    """Draws the sample's factors from ``section`` (nothing without one), one
    per bond in increasing id order; refused when the bonds file gave them
    already, and stiffness factors unless ``bond_law`` (its type) is
    linear_elastic_brittle."""
    if section is None:
        return
    order = np.argsort(sample.bonds[:, 0], kind="stable")
    for key, d, column, attr, stream in (("strength", section.strength, STRENGTH_COLUMN, "strength_factors", STRENGTH_STREAM),
                                         ("stiffness", section.stiffness, STIFFNESS_COLUMN, "stiffness_factors", STIFFNESS_STREAM)):
        if d is None:
            continue
        if getattr(sample, attr) is not None:
            raise InputError(f"invalid scenario key dispersion.{key}: the bonds file gives a {column} column already, "
                             f"expected one source of {key} factors (the column, or [dispersion], not both)")
        if key == "stiffness" and bond_law != "linear_elastic_brittle":
            raise InputError(f"invalid scenario key dispersion.stiffness: bond_law is {bond_law!r}, expected 'linear_elastic_brittle' "
                             "(stiffness factors scale a law's loads, which only the brittle law's are linear in)")
        k = np.empty(len(sample.bonds))
        k[order] = draw_factors(d, len(k), seed, stream)
        setattr(sample, attr, k)


def csv_factors(path: Path, rows: list[dict[str, Any]], number: Callable[..., float]) -> dict[str, np.ndarray | None]:
    """The ``strength_factor`` and ``stiffness_factor`` columns of a bonds
    CSV's rows (``number`` reads one value naming the file, line and column)
    as Sample keywords, None for a column not there; each value finite and > 0."""
    out: dict[str, np.ndarray | None] = {}
    for column, attr in ((STRENGTH_COLUMN, "strength_factors"), (STIFFNESS_COLUMN, "stiffness_factors")):
        if not rows or column not in rows[0]:
            out[attr] = None
            continue
        k = np.array([number(path, "sample.bonds", r, column, float) for r in rows])
        for r, x in zip(rows, k.tolist()):
            if not x > 0:
                raise InputError(f"invalid scenario key sample.bonds: {path} line {r['__line__']}, column {column}: got {x!r}, "
                                 f"expected a {column.replace('_', ' ')} > 0 (dimensionless)")
        out[attr] = k
    return out


def write_bonds_csv(path: str | Path, sample: Sample) -> Path:
    """The sample's bonds as the CSV the ``file`` generator reads: columns
    id,grain_i,grain_j, and strength_factor, stiffness_factor when the bonds
    have them."""
    from grainlink.io import write_csv

    header = ["id", "grain_i", "grain_j"]
    rows: list[list[float]] = [[int(b), int(i), int(j)] for b, i, j in sample.bonds.tolist()]
    for column, k in ((STRENGTH_COLUMN, sample.strength_factors), (STIFFNESS_COLUMN, sample.stiffness_factors)):
        if k is not None:
            header.append(column)
            rows = [r + [float(x)] for r, x in zip(rows, k.tolist())]
    return write_csv(path, header, rows)
