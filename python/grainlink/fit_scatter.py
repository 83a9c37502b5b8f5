"""The simulator's own scatter at each compared point (docs/calibration.md,
"The misfit").

A DEM run is not a smooth function of its parameters everywhere: past a
bond's rupture, which bond breaks in which step and the ringing that follows
make the force at a measured x differ between two runs whose parameters
differ by 0.1% by more than the measurement's noise. Compared at the
measurement's noise alone, those differences are read as information and
the likelihood becomes a comb of narrow spikes that no sampler of a few
hundred runs resolves (the tiny sample of examples/fit, bench/journal.md).
The misfit therefore takes, at each measured point, the measurement's
variance plus the simulator's scatter there:

    σ_i² = σ_test² + 2 s_i²

twice s_i², once for the run compared and once for the measured curve, itself
one realisation of a response that scatters so (a DEM curve, or a sample whose
first bond to break is as much a matter of chance).

s_i is measured, not guessed: once the filter's search has gathered
(SCATTER_LOCAL), K = SCATTER_RUNS × (d + 1) runs about a centre (the best run
so far), each parameter x set to x (1 + SCATTER_JITTER z), z a
scrambled Halton design on [−1, 1]^d; the linear model y_i ≈ a_i + J_i z
fitted to their curves by least squares, s_i² = RSS_i / (K − d − 1). Over
±0.1% the response's smooth part is linear to far below the noise, so what
the linear model leaves is the scatter. On a smooth simulator s_i ≈ 0 and the
misfit is the measurement's χ²."""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc
from typing import Any

#: K = SCATTER_RUNS × (d + 1) runs measure the scatter.
SCATTER_RUNS = 4
#: ... at relative offsets of each parameter within ±SCATTER_JITTER of the centre.
SCATTER_JITTER = 1e-3
#: The scatter is measured once the filter's tempered posterior spread (identifiability, in u) is below this...
SCATTER_LOCAL = 0.25
#: ... again when the best run has moved by more than this in u (normalised coordinates)...
SCATTER_MOVE = 0.02
#: ... unless it was below this fraction of the measurement's σ at every point: a smooth simulator.
SCATTER_NEGLIGIBLE = 0.1


def jitter_design(d: int, seed: int) -> np.ndarray:
    """The offsets z ∈ [−1, 1]^d of the K scatter runs (scrambled Halton)."""
    return 2.0 * qmc.Halton(d, scramble=True, seed=seed).random(SCATTER_RUNS * (d + 1)) - 1.0


def scatter_from_runs(z: np.ndarray, predictions: list[Any]) -> list[np.ndarray]:
    """Per measured test, s_i at each of its points (unit of y): the residual
    standard deviation of y ≈ a + J z over the scatter runs' ``predictions``
    (per run: per test, y_sim at the measured x)."""
    k, d = z.shape
    design = np.column_stack([np.ones(k), z])
    out = []
    for t in range(len(predictions[0])):
        y = np.array([p[t] for p in predictions])
        beta, *_ = np.linalg.lstsq(design, y, rcond=None)
        r = y - design @ beta
        out.append(np.sqrt(np.sum(r * r, axis=0) / (k - d - 1)))
    return out
