"""The fit of examples/fit (docs/calibration.md): the measured curve made by
grainlink itself with the bonds at TRUTH (away from the defaults 10.8e6 N/m,
1500 N), 2% noise added, then `grainlink fit` with each method; the figures
copied to docs/calibration/.

    python validation/fit_tiny_sample.py OUT [--figures] [--filter-only]"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from grainlink.fit import Fit
from grainlink.fit_runs import ScenarioEvaluator

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "fit"
TRUTH = {"bond_law.tensile_stiffness": 2.0e7, "criterion.tensile_strength": 2200.0}


def measured(path: Path, noise: float = 0.02, seed: int = 5) -> None:
    ev = ScenarioEvaluator(EXAMPLE / "tiny_sample.toml", workers=1)
    try:
        (r,) = ev.evaluate([TRUTH])
    finally:
        ev.close()
    x, y = r.curves["platen1_displacement_m"], r.curves["platen1_force_N"]
    y = y + noise * np.max(y) * np.random.default_rng(seed).standard_normal(len(y))
    path.write_text("displacement_m,force_N\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(x, y)))


def main(out: Path, figures: bool, methods=("bayesian_filter", "gaussian_process")) -> None:
    measured(EXAMPLE / "measured_tiny_sample.csv")
    for method in methods:
        fit = Fit.load(EXAMPLE / "fit_tiny_sample.toml")
        fit.spec.section.method = method
        if method == "gaussian_process":
            fit.spec.section.budget = 144  # one point at a time, its GP refitted: 144 as before
        t0 = time.perf_counter()
        result = fit.run(out / method, overwrite=True)
        info = json.loads((out / method / "fit.json").read_text())
        print(f"{method}: {info['simulations']} simulations, {time.perf_counter() - t0:.1f} s, best misfit "
              f"{info['best_misfit']:.3g}, notes {info['notes']}")
        for key, truth in TRUTH.items():
            p = info["parameters"][key]
            print(f"  {key}: truth {truth:.6g}, mean {p['mean']:.6g} ± {p['std']:.3g}, 95% {p['interval_95'][0]:.6g} – "
                  f"{p['interval_95'][1]:.6g}, MAP {p['map']:.6g}, identifiability {p['identifiability']:.3f}")
        if figures and method == "bayesian_filter":
            d = ROOT / "docs" / "calibration"
            d.mkdir(exist_ok=True)
            for f in ("fit.png", "posterior.png", "convergence.png"):
                shutil.copy(out / method / f, d / f"tiny_sample_{f}")
        del result


if __name__ == "__main__":
    main(Path(sys.argv[1]), "--figures" in sys.argv, ("bayesian_filter",) if "--filter-only" in sys.argv else
         ("bayesian_filter", "gaussian_process"))
