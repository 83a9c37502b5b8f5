"""Gaussian-process Bayesian optimisation, the comparison method of a fit
(docs/calibration.md, "The methods"; the filter is in
:mod:`grainlink.fit_methods`): ln χ² modelled by scikit-learn's
GaussianProcessRegressor (Matérn 5/2), one point at a time by expected
improvement over a Halton candidate set and around the best point; its
uncertainty is that of the surrogate posterior exp(−χ²_GP/2) p, weighted
samples of it drawn around the optimum (importance sampling): the posterior
the data would give if the surrogate were the simulator."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from grainlink.fit_methods import FitResult, Problem, Samples, _halton, normalised, posterior_summary


def _expected_improvement(mu: np.ndarray, sd: np.ndarray, best: float) -> np.ndarray:
    sd = np.maximum(sd, 1e-12)
    z = (best - mu) / sd
    improvement: np.ndarray = (best - mu) * stats.norm.cdf(z) + sd * stats.norm.pdf(z)
    return improvement


def _gp(u: np.ndarray, y: np.ndarray, seed: int, kernel: Any = None) -> Any:
    """A GP of y(u) (Matérn 5/2 with a length per parameter, plus noise); its
    hyperparameters fitted by maximum likelihood, or those of ``kernel`` kept."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    d = u.shape[1]
    fixed = kernel is not None
    if kernel is None:
        kernel = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(length_scale=np.full(d, 0.3), length_scale_bounds=(1e-3, 10.0),
                                                            nu=2.5) + WhiteKernel(1e-4, (1e-8, 1e-1))
    gp = GaussianProcessRegressor(kernel, normalize_y=True, optimizer=None if fixed else "fmin_l_bfgs_b",
                                  n_restarts_optimizer=0 if fixed else 1, random_state=seed)
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(u, y)
    return gp


#: The GP's hyperparameters are fitted again every this many points (kept in between).
GP_REFIT_EVERY = 5


def gaussian_process(problem: Problem) -> FitResult:
    """Gaussian-process Bayesian optimisation (see the module)."""
    sec = problem.spec.section
    rng = np.random.default_rng(sec.seed)
    d = problem.d
    n0 = min(max(2 * d + 2, 8), problem.points_budget)
    problem.run(_halton(d, n0, sec.seed), 0)
    history: list[dict[str, Any]] = []
    it, gp = 0, None

    def targets() -> tuple[np.ndarray, np.ndarray]:
        s = problem.s
        ok = np.isfinite(s.chi2)
        y = np.log(np.maximum(s.chi2, 1e-12))
        y[~ok] = np.max(y[ok]) + 1.0 if ok.any() else 0.0  # a failed run: worse than any seen
        return s.u, y

    while True:
        u, y = targets()
        best_u = u[int(np.argmin(y))]
        history.append({"iteration": it, "simulations": problem.s.simulations, "points": len(y),
                        "best_misfit": float(np.min(problem.s.chi2) / problem.n_data), "spread": None,
                        "temperature": 1.0, "ess": None})
        if problem.progress is not None:
            problem.progress(history[-1])
        if problem.left < 1:
            break
        it += 1
        gp = _gp(u, y, sec.seed + it, None if it % GP_REFIT_EVERY == 1 or gp is None else gp.kernel_)
        cand = np.vstack([_halton(d, 2048, sec.seed + it),
                          np.clip(best_u + 0.1 * rng.standard_normal((256, d)), 0, 1),
                          np.clip(best_u + 0.01 * rng.standard_normal((256, d)), 0, 1)])
        mu, sd = gp.predict(cand, return_std=True)
        problem.run(cand[[int(np.argmax(_expected_improvement(mu, sd, np.min(y))))]], it)
    u, y = targets()
    gp = _gp(u, y, sec.seed)
    surrogate = _surrogate_posterior(problem, gp, rng, sec.seed)
    # The runs' own weights (the band of fit.png, the scatter): their likelihood × prior.
    s = problem.s
    logw = np.where(np.isfinite(s.chi2), problem.log_prior(s.u) - 0.5 * (s.chi2 - np.min(s.chi2)), -np.inf)
    notes = ["the posterior is that of the Gaussian-process surrogate of ln χ² (the runs are an optimisation's, not "
             "draws of the posterior); its mean, spread and intervals are those of exp(−χ²_GP/2) × prior"]
    return FitResult("gaussian_process", problem.spec.keys, s, normalised(logw), surrogate, history, it + 1, False, notes)


def _surrogate_posterior(problem: Problem, gp: Any, rng: np.random.Generator, seed: int) -> dict[str, Any]:
    """The posterior of the surrogate χ² = exp(GP mean), by importance
    sampling: Halton points over the prior, then a Gaussian fitted to their
    weights (twice as wide) around the optimum, both as one mixture."""
    d = problem.d
    m = 8192
    a = _halton(d, m, seed + 7)
    la = problem.log_prior(a) - 0.5 * np.exp(gp.predict(a))
    wa = normalised(la)
    mean = wa @ a
    cov = 4.0 * ((a - mean).T @ ((a - mean) * wa[:, None])) + 1e-10 * np.eye(d)
    b = rng.multivariate_normal(mean, cov, size=4 * m)
    b = b[np.all((b >= 0) & (b <= 1), axis=1)][:m]
    if len(b) == 0:
        b = a
    u = np.vstack([a, b])
    gauss = stats.multivariate_normal(mean, cov, allow_singular=True)
    log_q = np.logaddexp(np.log(len(a) / len(u)) + 0.0, np.log(len(b) / len(u)) + gauss.logpdf(u))
    logw = problem.log_prior(u) - 0.5 * np.exp(gp.predict(u)) - log_q
    # posterior_summary works on the problem's points: a view with the surrogate's points in their place.
    view = Problem.__new__(Problem)
    view.__dict__.update(problem.__dict__)
    view.s = Samples(u, np.exp(gp.predict(u)), np.zeros(len(u), dtype=int))
    out = posterior_summary(view, logw)
    best = int(np.argmin(problem.s.chi2))
    out["map"] = problem.x_of(problem.s.u[[best]])[0]
    out["map_index"] = best
    return out
