"""What a fit writes into its folder (docs/calibration.md): ``fit.json``,
``material.toml``, ``samples.csv``, ``fit.png``, ``posterior.png``,
``convergence.png``, beside the runs (``runs/``, ``runs.parquet``,
``runs.csv``) and ``fit_spec.json``, the spec the folder belongs to (the same
command again continues the fit in it)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import grainlink
from grainlink._core import InputError
from grainlink.io import save_figure, write_csv, write_json
from grainlink.outdir import OutputFolder

if TYPE_CHECKING:
    from grainlink.fit import FitSpec
    from grainlink.fit_methods import FitResult
    from grainlink.fit_runs import Evaluator

#: A parameter whose posterior spread is above this fraction of its prior's is reported as not identified.
IDENTIFIED_BELOW = 0.5
_LAW_FAMILIES = ("bond_law", "criterion", "contact_law")
#: fit_spec.json's mark of a fit whose runs are campaign runs (campaign.json,
#: runs.parquet of grainlink.campaign_table, run ids of campaign_spec.run_id).
RUNS_FORMAT = "grainlink-campaign-1"


def spec_digest(spec: FitSpec) -> str:
    """sha256 of the spec without its budget (a larger budget goes on with the same runs)."""
    d = spec.to_dict()
    d["fit"].pop("budget", None)
    d["measured"] = [{"x": m.x.tolist(), "y": m.y.tolist()} for m in spec.measured]
    d["base"] = None if spec.base_path is None or not spec.base_path.is_file() else spec.base_path.read_text()
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def fit_folder(spec: FitSpec, out: str | Path, overwrite: bool) -> OutputFolder:
    """The fit's --out: a folder holding a fit of the same spec is continued in
    place; another non-empty folder is refused unless ``overwrite``."""
    out = Path(out)
    own = False
    marker = out / "fit_spec.json"
    if not overwrite and marker.is_file():
        try:
            m = json.loads(marker.read_text())
            own = m.get("digest") == spec_digest(spec)
        except (OSError, ValueError, AttributeError):
            m, own = {}, False
        if not own:
            raise InputError(f"invalid --out: {out} holds a fit of another spec (fit_spec.json differs); pass "
                             "--overwrite to replace it, or choose another folder")
        if m.get("runs_format") != RUNS_FORMAT:
            raise InputError(f"invalid --out: {out} holds a fit whose runs were written before fits ran as campaigns "
                             "(their run ids and runs.csv are not a campaign's, so it cannot be continued); pass "
                             "--overwrite to start it afresh, or choose another folder")
    inputs = [spec.source, spec.base_path, *(spec.base_dir / m.spec.curve for m in spec.measured)]
    folder = OutputFolder(out, overwrite=overwrite, own=own, inputs=inputs).check()
    return folder


def mark(root: Path, spec: FitSpec) -> None:
    write_json(root / "fit_spec.json", {"digest": spec_digest(spec), "spec": spec.to_dict(), "runs_format": RUNS_FORMAT,
                                        "grainlink_version": grainlink.__version__})


def _estimate(result: FitResult, kind: str) -> dict[str, float]:
    s = result.summary
    v = s["mean"] if kind == "mean" else s["map"]
    return {k: float(x) for k, x in zip(result.keys, v)}


def material_dict(spec: FitSpec, values: dict[str, float], evaluator: Evaluator) -> tuple[dict[str, Any], list[str]]:
    """The material (grain and laws, materials.py's sections) of the base
    scenario with ``values`` set; and the keys that are not part of a material."""
    from grainlink.materials import BondMaterial

    if hasattr(evaluator, "scenario_for"):
        sc = evaluator.scenario_for(spec.point(values, 0))
        r = sc.resolved()
        mat = {"grain": {"density": r["materials"][r["sample"]["material"]]["density"], "radius": r["sample"]["radius"],
                         "length": r["sample"]["length"]}, **{f: r[f] for f in _LAW_FAMILIES}}
    else:
        mat = BondMaterial().to_dict()
        for k, v in values.items():
            family, _, name = k.partition(".")
            if family in _LAW_FAMILIES and family in mat:
                mat[family][name] = v
    outside = [k for k in values if k.split(".")[0] not in _LAW_FAMILIES and k not in
               ("materials.0.density", "sample.radius", "sample.length")]
    BondMaterial.from_dict(mat)  # what --material will read
    return mat, outside


def fit_json(spec: FitSpec, result: FitResult) -> dict[str, Any]:
    s, n = result.summary, result.n_data
    params = {}
    for k, p in enumerate(spec.priors):
        ident = float(s["identifiability"][k])
        params[p.key] = {"prior": p.to_dict(), "mean": float(s["mean"][k]), "std": float(s["std"][k]),
                         "interval_95": [float(x) for x in s["interval"][k]], "map": float(s["map"][k]),
                         "identifiability": ident, "identified": ident < IDENTIFIED_BELOW}
    samp = result.samples
    failed = [{"run_ids": r, "status": st, "error": e} for r, st, e in zip(samp.run_ids, samp.status, samp.errors) if st != "ok"]
    return {
        "method": result.method, "estimate_in_material": spec.section.estimate, "parameters": params,
        "correlation": {"keys": list(result.keys), "matrix": np.asarray(s["corr"]).tolist()},
        "best_misfit": result.best_misfit(n), "best_chi_square": float(samp.chi2[result.best]), "data_points": n,
        "simulations": samp.simulations, "points": len(samp.chi2), "failed_points": len(failed),
        "iterations": result.iterations, "converged": result.converged, "effective_sample_size": s["ess"],
        "history": result.history, "notes": result.notes, "failed": failed,
        "measured": [{"name": m.name, "curve": m.spec.curve, "points": len(m.x), "sigma": m.sigma,
                      "simulator_scatter": [float(v) for v in (result.scatter[t] if result.scatter else np.zeros(len(m.x)))]}
                     for t, m in enumerate(spec.measured)],
        "scatter_runs": result.scatter_log,
        "grainlink_version": grainlink.__version__,
    }


def write_fit(spec: FitSpec, result: FitResult, root: Path, evaluator: Evaluator) -> dict[str, Any]:
    """Writes every output of a fit into ``root``; returns fit.json's content."""
    from grainlink.materials import BondMaterial

    info = fit_json(spec, result)
    mean, best = _estimate(result, "mean"), _estimate(result, "map")
    used = mean if spec.section.estimate == "mean" else best
    mat, outside = material_dict(spec, used, evaluator)
    header = [f"grainlink fit ({result.method}) of {spec.source or 'a spec'}: this file holds the posterior "
              f"{'mean' if spec.section.estimate == 'mean' else 'maximum (MAP)'} (fit.estimate = {spec.section.estimate!r})"]
    header += [f"{k}: mean {mean[k]:.6g}, MAP {best[k]:.6g}, std {info['parameters'][k]['std']:.3g}, "
               f"identifiability {info['parameters'][k]['identifiability']:.2f}" for k in spec.keys]
    if outside:
        header.append("fitted but not part of a material (set them in your scenario): " +
                      ", ".join(f"{k} = {used[k]:.6g}" for k in outside))
    BondMaterial.from_dict(mat).save(root / "material.toml", "\n".join(header))
    info["material"] = {"file": "material.toml", "estimate": spec.section.estimate, "mean": mean, "map": best,
                        "not_in_material": outside}
    write_json(root / "fit.json", info)
    samp = result.samples
    x = np.column_stack([p.from_unit(samp.u[:, k]) for k, p in enumerate(spec.priors)])
    write_csv(root / "samples.csv", ["point", "iteration", *spec.keys, "misfit", "status", "weight", "run_ids"],
              [[i, int(samp.iteration[i]), *map(float, x[i]), float(samp.chi2[i] / result.n_data) if np.isfinite(samp.chi2[i]) else "",
                samp.status[i], float(result.weights[i]), ";".join(samp.run_ids[i])] for i in range(len(samp.chi2))])
    plot_fit(spec, result, root / "fit.png")
    plot_posterior(spec, result, x, root / "posterior.png")
    plot_convergence(result, root / "convergence.png")
    return info


def plot_fit(spec: FitSpec, result: FitResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from grainlink.fit_methods import weighted_quantile

    samp, w = result.samples, result.weights
    n = len(spec.measured)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, 4.2), squeeze=False)
    ok = [i for i, p in enumerate(samp.predictions) if p is not None and w[i] > 0]
    for t, (m, ax) in enumerate(zip(spec.measured, axes[0])):
        if ok:
            preds = np.array([samp.predictions[i][t] for i in ok])
            ww = w[ok]
            band = np.array([weighted_quantile(preds[:, j], ww, [0.025, 0.975]) for j in range(len(m.x))])
            ax.fill_between(m.x, band[:, 0], band[:, 1], color="tab:orange", alpha=0.35, lw=0,
                            label="95% band of the posterior's runs")
        ax.plot(m.x, m.y, "k.", ms=3, label=f"measured (σ = {m.sigma:.3g})")
        bx, by = samp.curves[result.best][t]
        keep = np.maximum.accumulate(bx) <= 1.05 * np.max(m.x)
        ax.plot(bx[keep], by[keep], color="tab:blue", lw=1.5, label=f"best run (χ²/n = {result.best_misfit(result.n_data):.3g})")
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-2, 4))
        ax.set_xlabel(m.spec.x)
        ax.set_ylabel(m.spec.y)
        ax.set_title(m.name)
        ax.legend(fontsize=8)
    fig.suptitle(f"grainlink fit ({result.method}): {samp.simulations} simulations")
    save_figure(fig, path)
    plt.close(fig)


def plot_posterior(spec: FitSpec, result: FitResult, x: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = len(spec.priors)
    w = result.weights
    order = np.argsort(w)
    s = result.summary
    fig, axes = plt.subplots(d, d, figsize=(2.6 * d + 1, 2.6 * d + 0.5), squeeze=False)
    for i in range(d):
        for j in range(d):
            ax = axes[i][j]
            pi, pj = spec.priors[i], spec.priors[j]
            if j > i:
                ax.axis("off")
                continue
            if i == j:
                lo, hi = s["interval"][i]
                pad = max(hi - lo, 1e-12 * abs(hi))
                bins = np.linspace(max(pi.low, lo - pad), min(pi.high, hi + pad), 31)
                ax.hist(np.clip(x[:, i], bins[0], bins[-1]), bins=bins, weights=w, color="tab:orange")
                ax.axvline(s["mean"][i], color="k", lw=1)
                ax.set_yticks([])
                ax.set_title(f"{pi.key}\nidentifiability {s['identifiability'][i]:.2f}", fontsize=8)
            else:
                sc = ax.scatter(x[order, j], x[order, i], c=np.log10(np.maximum(w[order], 1e-12)), s=8 + 60 * w[order] / max(w.max(), 1e-300),
                                cmap="viridis", vmin=-6, vmax=0)
                ax.plot(s["map"][j], s["map"][i], "r+", ms=10)
                ax.set_xlim(pj.low, pj.high)
                ax.set_ylim(pi.low, pi.high)
                if pj.log:
                    ax.set_xscale("log")
                if pi.log:
                    ax.set_yscale("log")
            if i == d - 1:
                ax.set_xlabel(pj.key, fontsize=8)
            if j == 0 and i != j:
                ax.set_ylabel(pi.key, fontsize=8)
            ax.tick_params(labelsize=7)
    if d > 1:
        fig.colorbar(sc, ax=axes[:, -1].tolist(), label="log10 posterior weight of the run")
    fig.suptitle(f"posterior ({result.method}): weighted runs, MAP +", fontsize=10)
    save_figure(fig, path)
    plt.close(fig)


def plot_convergence(result: FitResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = result.history
    sims = [r["simulations"] for r in h]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    a.semilogy(sims, [r["best_misfit"] for r in h], "o-")
    a.axhline(1.0, color="gray", ls=":", lw=1)
    a.set_xlabel("simulations")
    a.set_ylabel("best misfit χ²/n")
    spread = [(s, r["spread"]) for s, r in zip(sims, h) if r["spread"] is not None]
    if spread:
        b.plot(*zip(*spread), "o-", label="this iteration's runs, at temperature T")
        # The posterior (all runs, T = 1) once a few runs carry it (before, its spread is that of one run).
        post = [(s, r["posterior_spread"]) for s, r in zip(sims, h) if (r.get("posterior_ess") or 0) >= 4]
        if post:
            b.plot(*zip(*post), "^-", label="all runs at T = 1 (the posterior), once ESS ≥ 4")
        b.set_ylim(0, 1.05 * max(1.0, *(v for _, v in spread)))
        b2 = b.twinx()
        b2.semilogy(sims, [min(r["temperature"], 1e6) for r in h], "s--", color="tab:red", ms=4)
        b2.set_ylabel("temperature T (shown up to 1e6)", color="tab:red")
        b.legend(fontsize=8, loc="lower left")
    else:
        b.text(0.5, 0.5, "spread: computed once, at the end\n(surrogate posterior)", ha="center", va="center",
               transform=b.transAxes)
    b.set_xlabel("simulations")
    b.set_ylabel("mean posterior spread / prior spread")
    fig.suptitle(f"convergence ({result.method})")
    save_figure(fig, path)
    plt.close(fig)
