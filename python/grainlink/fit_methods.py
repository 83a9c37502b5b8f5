"""The methods of a fit, on the evaluator interface of :mod:`grainlink.fit_runs`.

Every method works in the normalised coordinates u ∈ [0, 1]^d of the priors
(:class:`grainlink.fit.Prior`). The misfit of a point is

    χ² = Σ_tests Σ_i ((y_sim(x_i) − y_i) / σ_test)²,     σ_test = noise × max|y|,

the simulated curve interpolated at the measured x_i (from 0 to ``until``);
its likelihood is exp(−χ²/2). A point whose run failed or diverged has zero
likelihood.

- ``bayesian_filter``: the iterative Bayesian filter (Cheng et al. 2019,
  CMAME 350, as GrainLearning): a scrambled Halton first iteration; the
  posterior weights of all runs so far, w ∝ L^{1/T} p / q (q the mixture of
  the iterations' proposals, so every run counts), with the temperature T ≥ 1
  the smallest that gives an effective sample size of ``target_ess`` × the
  points of an iteration; the runs resampled by their weights and a
  Gaussian mixture fitted to them (scikit-learn's BayesianGaussianMixture);
  the next iteration drawn from it within [0, 1]^d. It stops once T = 1
  (the posterior of the measurement's noise is resolved) and its spread
  changes by less than SPREAD_TOLERANCE in an iteration, or at the budget.
- ``gaussian_process`` (:mod:`grainlink.fit_gp`): Bayesian optimisation of ln χ² with scikit-learn's
  GaussianProcessRegressor (Matérn 5/2), one point at a time by expected
  improvement over a Halton candidate set and around the best point; its
  uncertainty is that of the surrogate posterior exp(−χ²_GP/2) p, weighted
  samples of it drawn around the optimum (importance sampling): the
  posterior the data would give if the surrogate were the simulator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from scipy import special, stats
from scipy.stats import qmc

from grainlink._core import InputError
from grainlink.fit_runs import RunResult
from grainlink.fit_scatter import SCATTER_LOCAL, SCATTER_MOVE, SCATTER_NEGLIGIBLE

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from grainlink.fit import FitSpec, Measured
    from grainlink.fit_runs import Evaluator

#: The filter stops when the posterior's mean spread changes by less than this in an iteration (at T = 1).
SPREAD_TOLERANCE = 0.1
#: ... and once the posterior's effective sample size is at least this many runs per parameter.
MIN_ESS = 10
#: The share of an iteration's points the filter draws from the linearised posterior, and its widening.
LINEARISED_SHARE = 0.5
LINEARISED_WIDEN = 1.5
#: The linearisation is fitted to the best LINEARISED_RUNS × (d + 1) runs so far.
LINEARISED_RUNS = 2
#: Largest number of Gaussian components of the filter's proposal.
MAX_COMPONENTS = 8


def interpolated(measured: Measured, curves: dict[str, Any] | None) -> np.ndarray:
    """The simulated y at the measured x: the simulated x as its running
    maximum (a curve that stops early holds its last value)."""
    assert curves is not None  # an ok run has its curves
    xs = np.maximum.accumulate(np.asarray(curves[measured.spec.simulated_x], dtype=float))
    ys = np.asarray(curves[measured.spec.simulated_y], dtype=float)
    y: np.ndarray = np.interp(measured.x, xs, ys)
    return y


def chi_square(measured: Measured, predicted: np.ndarray, sigma: np.ndarray | None = None) -> float:
    """Σ ((y_sim − y)/σ_i)² of one test (the module's misfit); σ_i the
    measurement's σ unless given (per point, with the simulator's scatter:
    :mod:`grainlink.fit_scatter`)."""
    r = (predicted - measured.y) / (measured.sigma if sigma is None else sigma)
    return float(r @ r)


@dataclass
class Samples:
    """The points run so far (u coordinates) and what they gave."""

    u: np.ndarray
    chi2: np.ndarray  # inf for a failed or diverged point
    iteration: np.ndarray
    predictions: list[Any] = field(default_factory=list)  # per point: per test, y_sim at the measured x (None if failed)
    curves: list[Any] = field(default_factory=list)  # per point: per test, (x_sim, y_sim) (None if failed)
    run_ids: list[Any] = field(default_factory=list)
    status: list[Any] = field(default_factory=list)
    errors: list[Any] = field(default_factory=list)
    simulations: int = 0


class Problem:
    """The spec and the evaluator, seen by a method: points in u in, misfits out."""

    def __init__(self, spec: FitSpec, evaluator: Evaluator, progress: Callable[[Any], None] | None = None) -> None:
        self.spec = spec
        self.evaluator = evaluator
        self.progress = progress
        self.priors = spec.priors
        self.d = len(spec.priors)
        self.tests = len(spec.measured)
        self.points_budget = spec.section.budget // self.tests
        self.n_data = sum(len(m.x) for m in spec.measured)
        self.s = Samples(np.zeros((0, self.d)), np.zeros(0), np.zeros(0, dtype=int))
        #: per test, the simulator's scatter s_i at each measured point (fit_scatter; zero until measured)
        self.scatter = [np.zeros(len(m.x)) for m in spec.measured]
        #: the scatter's measurements: centre (parameters), run ids, points spent
        self.scatter_log: list[dict[str, Any]] = []
        self.extra_points = 0

    def sigmas(self) -> list[np.ndarray]:
        """Per test, σ_i = √(σ_test² + 2 s_i²) at each measured point (fit_scatter)."""
        return [np.sqrt(m.sigma**2 + 2.0 * s * s) for m, s in zip(self.spec.measured, self.scatter)]

    def _evaluate(self, x: np.ndarray) -> list[tuple[list[RunResult], RunResult | None, list[np.ndarray] | None, list[Any] | None]]:
        """Runs the points ``x`` (parameters), one run per measured test each:
        per point, its results and its predictions at the measured x (None if
        a run failed or its curves cannot be compared)."""
        points = []
        for row in x:
            values = {p.key: float(v) for p, v in zip(self.priors, row)}
            points += [self.spec.point(values, t) for t in range(self.tests)]
        results = self.evaluator.evaluate(points)
        out: list[tuple[list[RunResult], RunResult | None, list[np.ndarray] | None, list[Any] | None]] = []
        for k in range(len(x)):
            rs = results[k * self.tests:(k + 1) * self.tests]
            self.s.simulations += len(rs)
            bad = next((r for r in rs if r.status != "ok"), None)
            preds: list[np.ndarray] | None = None
            curves: list[Any] | None = None
            if bad is None:
                try:
                    preds = [interpolated(m, r.curves) for m, r in zip(self.spec.measured, rs)]
                    curves = [(np.asarray(r.curves[m.spec.simulated_x]), np.asarray(r.curves[m.spec.simulated_y]))
                              for m, r in zip(self.spec.measured, rs) if r.curves is not None]
                except (KeyError, ValueError) as e:
                    bad = RunResult("failed", error=f"the run's curves cannot be compared: {e!r}")
            out.append((rs, bad, preds, curves))
        return out

    def measure_scatter(self, centre_u: np.ndarray, seed: int) -> bool:
        """The simulator's scatter measured about ``centre_u`` (fit_scatter),
        then every run's χ² again with it. False (nothing changed) when the
        budget has no room or a scatter run failed."""
        from grainlink.fit_scatter import SCATTER_JITTER, jitter_design, scatter_from_runs

        z = jitter_design(self.d, seed)
        if self.left < len(z) + max(4, self.d + 1):
            return False
        centre = self.x_of(centre_u[None, :])[0]
        x = centre * (1.0 + SCATTER_JITTER * z)
        runs = self._evaluate(x)
        self.extra_points += len(z)
        self.scatter_log.append({"centre": {p.key: float(v) for p, v in zip(self.priors, centre)},
                                 "relative_offsets": SCATTER_JITTER, "run_ids": [[r.run_id for r in rs] for rs, *_ in runs]})
        if any(preds is None for _, _, preds, _ in runs):
            self.scatter_log[-1]["error"] = next(b.error for _, b, p, _ in runs if p is None and b is not None)
            return False
        self.scatter = scatter_from_runs(z, [preds for _, _, preds, _ in runs])
        sig = self.sigmas()
        for k, preds in enumerate(self.s.predictions):
            if preds is not None:
                self.s.chi2[k] = sum(chi_square(m, p, g) for m, p, g in zip(self.spec.measured, preds, sig))
        return True

    def x_of(self, u: np.ndarray) -> np.ndarray:
        return np.column_stack([p.from_unit(u[:, k]) for k, p in enumerate(self.priors)])

    def log_prior(self, u: np.ndarray) -> np.ndarray:
        total: np.ndarray = np.sum([p.log_density_unit(u[:, k]) for k, p in enumerate(self.priors)], axis=0)
        return total

    @property
    def left(self) -> int:
        return self.points_budget - len(self.s.chi2) - self.extra_points

    def run(self, u: np.ndarray, iteration: int) -> np.ndarray:
        """Evaluates the points ``u`` (one run per measured test each) and
        records them; returns their χ²."""
        s = self.s
        chi2 = np.empty(len(u))
        sig = self.sigmas()
        for k, (rs, bad, preds, curves) in enumerate(self._evaluate(self.x_of(u))):
            chi2[k] = math.inf if bad is not None or preds is None else sum((chi_square(m, p, g) for m, p, g in
                                                                              zip(self.spec.measured, preds, sig)), 0.0)
            if not math.isfinite(chi2[k]) and bad is None:
                chi2[k] = math.inf
                bad = RunResult("diverged", error="non-finite misfit")
            s.predictions.append(None if bad is not None else preds)
            s.curves.append(None if bad is not None else curves)
            s.run_ids.append([r.run_id for r in rs])
            s.status.append("ok" if bad is None else bad.status)
            s.errors.append(None if bad is None else bad.error)
        s.u = np.vstack([s.u, u])
        s.chi2 = np.concatenate([s.chi2, chi2])
        s.iteration = np.concatenate([s.iteration, np.full(len(u), iteration)])
        if not np.any(np.isfinite(s.chi2)):
            first = next(e for e in s.errors if e)
            raise InputError(f"invalid fit: every run so far failed or diverged ({len(s.chi2)} points; the first: {first}); "
                             "nothing to weigh (the runs are kept in runs/ and runs.csv)")
        return chi2


def ess(logw: np.ndarray) -> float:
    """Effective sample size (Σw)²/Σw² of log-weights."""
    if not np.any(np.isfinite(logw)):
        return 0.0
    w = np.exp(logw - np.max(logw))
    return float(w.sum() ** 2 / (w @ w))


def normalised(logw: np.ndarray) -> np.ndarray:
    w = np.exp(logw - np.max(logw))
    p: np.ndarray = w / w.sum()
    return p


def weighted_quantile(x: np.ndarray, w: np.ndarray, q: float | Sequence[float] | np.ndarray) -> np.ndarray:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    cw = (cw - 0.5 * w[order]) / cw[-1]
    quantiles: np.ndarray = np.interp(q, cw, x[order])
    return quantiles


def posterior_summary(problem: Problem, logw: np.ndarray) -> dict[str, Any]:
    """Mean, std, 95% interval, identifiability (posterior std over prior
    std, in u), correlation and MAP of weighted points."""
    s, w = problem.s, normalised(logw)
    x = problem.x_of(s.u)
    mean_x = w @ x
    cov = (x - mean_x).T @ ((x - mean_x) * w[:, None])
    std_x = np.sqrt(np.clip(np.diag(cov), 0, None))
    mean_u = w @ s.u
    std_u = np.sqrt(np.clip(w @ (s.u - mean_u) ** 2, 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std_x, std_x)
    corr[~np.isfinite(corr)] = 0.0
    np.fill_diagonal(corr, 1.0)
    logpost = problem.log_prior(s.u) - 0.5 * s.chi2
    imap = int(np.argmax(np.where(np.isfinite(logpost), logpost, -np.inf)))
    out = {"mean": mean_x, "std": std_x, "corr": corr, "map": x[imap], "map_index": imap,
           "interval": np.array([weighted_quantile(x[:, k], w, [0.025, 0.975]) for k in range(problem.d)]),
           "identifiability": np.array([std_u[k] / p.unit_std() for k, p in enumerate(problem.priors)]),
           "ess": ess(logw), "weights": w}
    out["spread"] = float(np.mean(out["identifiability"]))
    return out


@dataclass
class FitResult:
    """What a fit found (see docs/calibration.md and fit.json)."""

    method: str
    keys: list[Any]
    samples: Samples
    weights: np.ndarray  # posterior weight of each point run (the band, the scatter)
    summary: dict[str, Any]  # posterior_summary of the final posterior
    history: list[Any]  # per iteration: simulations, best_misfit, spread, temperature, ess
    iterations: int
    converged: bool
    notes: list[Any] = field(default_factory=list)
    n_data: int = 0  # measured points compared, over all tests
    scatter: list[Any] = field(default_factory=list)  # per test: the simulator's scatter s_i at each point (fit_scatter)
    scatter_log: list[Any] = field(default_factory=list)  # the scatter's measurements (centre, run ids)

    @property
    def best(self) -> int:
        return int(np.argmin(self.samples.chi2))

    def best_misfit(self, n_data: int) -> float:
        """χ²/n of the best run (about 1 when the model fits within the noise)."""
        return float(self.samples.chi2[self.best] / n_data)


def _halton(d: int, n: int, seed: int) -> np.ndarray:
    return qmc.Halton(d, scramble=True, seed=seed).random(n)


def _temperature(base: np.ndarray, chi2: np.ndarray, target: float) -> float:
    """The smallest T ≥ 1 with ESS(base − χ²/2T) ≥ target, scanned in ln T
    (with the proposals of all iterations in the weights, the ESS need not
    grow with T: failing the target, the T of the largest ESS)."""
    temps = np.exp(np.linspace(0.0, math.log(1e12), 241))
    values = np.array([ess(base - chi2 / (2 * t)) for t in temps])
    hit = np.flatnonzero(values >= target)
    if len(hit) == 0:
        return float(temps[int(np.argmax(values))])
    k = int(hit[0])
    if k == 0:
        return 1.0
    lo, hi = math.log(temps[k - 1]), math.log(temps[k])
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ess(base - chi2 / (2 * math.exp(mid))) < target else (lo, mid)
    return math.exp(hi)


class _Proposal:
    """A mixture of Gaussians (weights, means, covariances) truncated to
    [0, 1]^d: its draws and its log density."""

    def __init__(self, weights: ArrayLike, means: ArrayLike, covs: ArrayLike, rng: np.random.Generator) -> None:
        self.w = np.asarray(weights, dtype=float) / np.sum(weights)
        self.mu = np.asarray(means, dtype=float)
        self.cov = np.asarray(covs, dtype=float)
        self.chol = np.linalg.cholesky(self.cov)
        self.rng = rng
        self.log_accept = 0.0

    def _draw(self, n: int) -> np.ndarray:
        k = self.rng.choice(len(self.w), size=n, p=self.w)
        z = self.rng.standard_normal((n, self.mu.shape[1]))
        draws: np.ndarray = self.mu[k] + np.einsum("nij,nj->ni", self.chol[k], z)
        return draws

    def sample(self, n: int) -> np.ndarray:
        kept: list[np.ndarray] = []
        drawn = 0
        while sum(len(a) for a in kept) < n and drawn < 10_000 * n:
            a = self._draw(4 * n)
            drawn += len(a)
            kept.append(a[np.all((a >= 0) & (a <= 1), axis=1)])
        inside = np.vstack(kept)
        # The mass of the mixture inside the cube, estimated from all draws (the truncation's normalisation).
        self.log_accept = math.log(max(len(inside), 1) / drawn)
        if len(inside) < n:  # a mixture almost all outside: the rest uniform
            inside = np.vstack([inside, self.rng.random((n - len(inside), self.mu.shape[1]))])
        return inside[:n]

    def log_density(self, u: np.ndarray) -> np.ndarray:
        inside = np.all((u >= 0) & (u <= 1), axis=1)
        comps = np.array([math.log(w) + stats.multivariate_normal(m, c, allow_singular=True).logpdf(u)
                          for w, m, c in zip(self.w, self.mu, self.cov)]).reshape(len(self.w), -1)
        return np.where(inside, special.logsumexp(comps, axis=0) - self.log_accept, -np.inf)


def _linearised_posterior(problem: "Problem") -> tuple[np.ndarray, np.ndarray] | None:
    """The Gauss–Newton posterior of the curves linearised about the best
    runs so far: y/σ ≈ a + J (u − ū) fitted to them by least squares, then
    N(ū + Σ Jᵀ (y_obs/σ − a), Σ = (JᵀJ)⁻¹) (flat prior in u). None when the
    runs cannot support the fit."""
    s = problem.s
    d = problem.d
    ok = [i for i, p in enumerate(s.predictions) if p is not None]
    if len(ok) < d + 2:
        return None
    ok = sorted(ok, key=lambda i: s.chi2[i])[:LINEARISED_RUNS * (d + 1)]
    sig = problem.sigmas()
    y = np.array([np.concatenate([p / g for p, g in zip(s.predictions[i], sig)]) for i in ok])
    obs = np.concatenate([m.y / g for m, g in zip(problem.spec.measured, sig)])
    ww = np.full(len(ok), 1.0 / len(ok))
    ubar = ww @ s.u[ok]
    X = np.column_stack([np.ones(len(ok)), s.u[ok] - ubar])
    A = X.T @ (X * ww[:, None]) + 1e-12 * np.eye(d + 1)
    try:
        beta = np.linalg.solve(A, X.T @ (y * ww[:, None]))
        J = beta[1:].T
        cov = np.linalg.inv(J.T @ J + 1e-9 * np.eye(d))
    except np.linalg.LinAlgError:
        return None
    mean = ubar + cov @ (J.T @ (obs - beta[0]))
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        return None
    return np.clip(mean, 0, 1), 0.5 * (cov + cov.T)


def _fit_mixture(u: np.ndarray, w: np.ndarray, rng: np.random.Generator, seed: int) -> Any:
    """A BayesianGaussianMixture fitted to the runs resampled by their weights."""
    from sklearn.mixture import BayesianGaussianMixture

    n = len(u)
    idx = rng.choice(n, size=max(20 * int(ess(np.log(w + 1e-300))), 400), p=w)
    x = u[idx]
    unique = len(np.unique(idx))
    k = max(1, min(MAX_COMPONENTS, unique // (2 * u.shape[1] + 2)))
    gmm = BayesianGaussianMixture(n_components=k, covariance_type="full", weight_concentration_prior=1.0 / k,
                                  reg_covar=1e-6, max_iter=500, n_init=2, random_state=seed)
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gmm.fit(x)
    return gmm


def bayesian_filter(problem: Problem) -> FitResult:
    """The iterative Bayesian filter (see the module)."""
    sec = problem.spec.section
    from grainlink.fit import first_iteration

    n_it = first_iteration(sec, problem.d)
    rng = np.random.default_rng(sec.seed)
    proposals: list[Any] = [None]  # None: the uniform first iteration
    counts: list[int] = []
    history: list[dict[str, Any]] = []
    u = _halton(problem.d, n_it, sec.seed)
    it, converged = 0, False
    scatter_centre, scatter_smooth = None, False
    while True:
        problem.run(u, it)
        counts.append(len(u))
        s = problem.s
        if sec.simulator_scatter and history and history[-1]["spread"] < SCATTER_LOCAL:
            # The simulator's scatter (fit_scatter), measured about the best run once the search has
            # gathered (the last iteration's tempered spread below SCATTER_LOCAL: the best run is then in
            # the posterior's region, not one of a first design's), again when the best has moved.
            # A scatter below SCATTER_NEGLIGIBLE of the noise everywhere: a smooth simulator, not measured again.
            best_u = s.u[int(np.argmin(s.chi2))]
            if scatter_centre is None or (not scatter_smooth and np.max(np.abs(best_u - scatter_centre)) > SCATTER_MOVE):
                if problem.measure_scatter(best_u, sec.seed + 1000 + it):
                    scatter_centre = best_u
                    scatter_smooth = all(np.max(sc) < SCATTER_NEGLIGIBLE * m.sigma
                                         for sc, m in zip(problem.scatter, problem.spec.measured))
        n = len(s.chi2)
        logq = np.full((len(proposals), n), -np.inf)
        for t, q in enumerate(proposals):
            logq[t] = 0.0 if q is None else q.log_density(s.u)
        log_mix = special.logsumexp(logq + np.log(np.array(counts) / n)[:, None], axis=0)
        ok = np.isfinite(s.chi2)
        chi2 = np.where(ok, s.chi2, 0.0)
        # All runs so far, weighted against the mixture of every iteration's proposal: the posterior.
        base = np.where(ok, problem.log_prior(s.u) - log_mix, -np.inf)
        # This iteration's runs against their own proposal (as GrainLearning): the temperature, the resampling.
        own = np.where(ok & (s.iteration == it), problem.log_prior(s.u) - logq[-1], -np.inf)
        temp = _temperature(own, chi2, sec.target_ess * counts[-1])
        tempered = posterior_summary(problem, own - chi2 / (2 * temp))
        final = posterior_summary(problem, base - chi2 / 2)
        history.append({"iteration": it, "simulations": s.simulations, "points": n,
                        "best_misfit": float(np.min(s.chi2) / problem.n_data), "spread": tempered["spread"],
                        "temperature": temp, "ess": tempered["ess"], "posterior_spread": final["spread"],
                        "posterior_ess": final["ess"]})
        if problem.progress is not None:
            problem.progress(history[-1])
        if temp == 1.0 and len(history) > 1 and history[-2]["temperature"] == 1.0 and final["ess"] >= MIN_ESS * problem.d:
            prev = history[-2]["posterior_spread"]
            if abs(final["spread"] - prev) <= SPREAD_TOLERANCE * prev:
                converged = True
                break
        m = min(n_it, problem.left)
        if m < max(4, problem.d + 1):
            break
        it += 1
        gmm = _fit_mixture(s.u, tempered["weights"], rng, sec.seed + it)
        weights, means, covs = list(gmm.weights_), list(gmm.means_), list(gmm.covariances_)
        lin = _linearised_posterior(problem) if sec.linearised_proposal else None
        if lin is not None:
            # grainlink's addition to the filter: a component at the Gauss–Newton
            # posterior of the curves (its spread ×LINEARISED_WIDEN), drawing
            # LINEARISED_SHARE of the points; the weights stay exact (w ∝ L p / q).
            weights = [(1 - LINEARISED_SHARE) * x / sum(weights) for x in weights] + [LINEARISED_SHARE]
            means.append(lin[0])
            covs.append(lin[1] * LINEARISED_WIDEN**2 + 1e-10 * np.eye(problem.d))
        q = _Proposal(weights, means, covs, rng)
        u = q.sample(m)
        proposals.append(q)
    notes = []
    least = 2 * problem.d + 2
    if final["ess"] < least:
        # Too few runs carry the posterior of the noise: the smallest temperature at which
        # enough do (all runs, the same weights), a wider and so conservative posterior.
        t_final = _temperature(base, chi2, least)
        final = posterior_summary(problem, base - chi2 / (2 * t_final))
        notes.append(f"the budget ran out before the posterior of the measurement's noise was resolved (effective sample "
                     f"size below {least} at T = 1): the intervals are those of the likelihood tempered by T = {t_final:.3g}, "
                     "wider than the posterior's")
    if sec.simulator_scatter and scatter_centre is None:
        notes.append("the simulator's scatter was not measured (the search had not gathered, tempered spread below "
                     f"{SCATTER_LOCAL}, with room left in the budget): the misfit is the measurement's noise alone")
    return FitResult("bayesian_filter", problem.spec.keys, problem.s, final["weights"], final, history, it + 1, converged, notes)


def _gaussian_process(problem: Problem) -> FitResult:
    """Gaussian-process Bayesian optimisation (grainlink.fit_gp)."""
    from grainlink.fit_gp import gaussian_process

    return gaussian_process(problem)


METHOD_FUNCTIONS = {"bayesian_filter": bayesian_filter, "gaussian_process": _gaussian_process}


def run_method(spec: FitSpec, evaluator: Evaluator, progress: Callable[[Any], None] | None = None) -> FitResult:
    """Runs the spec's method on the evaluator."""
    problem = Problem(spec, evaluator, progress)
    result = METHOD_FUNCTIONS[spec.section.method](problem)
    result.n_data = problem.n_data
    result.scatter, result.scatter_log = problem.scatter, problem.scatter_log
    return result
