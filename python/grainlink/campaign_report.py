"""A campaign's report: the table of runs planned (``--dry-run``), the
summary table by group (mean, std, min, max of each metric over the runs
that share the varied keys' values, the replicates), a Weibull fit of the
strength over replicates, and campaign.png. It reads the campaign's files
(campaign.json, runs.parquet), never a live run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from grainlink._core import InputError

if TYPE_CHECKING:
    from grainlink.campaign import Campaign

#: The metrics shown, by their summary key; ``{w}`` is the watched platen.
METRICS = (("platens.{w}.peak_force_N", "peak force (N)"), ("platens.{w}.stiffness_N_per_m", "stiffness (N/m)"),
           ("platens.{w}.travel_at_peak_m", "travel at peak (m)"), ("broken_bonds", "broken bonds"))
#: Fewest replicates of a group for a Weibull fit.
WEIBULL_MIN = 5


def _text(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else json.dumps(v) if not isinstance(v, str) else v


def _exact(v: Any) -> str:
    """A value as the key of its group: floats to the last digit (two design
    points that agree to 6 digits are still two points)."""
    return repr(v) if isinstance(v, float) else _text(v)


def _aligned(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(line.rstrip() for line in lines)


def plan_text(campaign: Campaign) -> str:
    """``--dry-run``: one line a run (run_id, the varied keys, seed)."""
    spec = campaign.spec
    parts = [f"grid {' × '.join(str(len(v)) for v in spec.grid.values())}" if spec.grid else None,
             f"design {spec.design['method']} of {spec.design['count']} points" if spec.design else None,
             f"seeds {spec.seeds}" if spec.seeds is not None else None]
    head = f"# {spec.name}: {len(campaign.runs)} runs of {spec.base_text} ({', '.join(p for p in parts if p) or 'the base alone'})"
    columns = ["run_id", *spec.keys, "seed"]
    return head + "\n" + _aligned(columns, [[_text(r[c]) for c in columns] for r in campaign.table()])


def read_campaign(folder: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """campaign.json and the rows of runs.parquet (InputError if missing)."""
    import pyarrow.parquet as pq

    folder = Path(folder)
    meta_path, table = folder / "campaign.json", folder / "runs.parquet"
    if not meta_path.is_file() or not table.is_file():
        raise InputError(f"invalid campaign folder {folder}: expected campaign.json and runs.parquet there "
                         "(the --out of grainlink campaign)")
    try:
        meta = json.loads(meta_path.read_text())
        rows = pq.read_table(table).to_pylist()
    except Exception as e:  # noqa: BLE001 - any unreadable file is bad input
        raise InputError(f"invalid campaign folder {folder}: {e}") from None
    return meta, rows


def keys_of(meta: dict[str, Any]) -> list[str]:
    keys = list(meta["spec"]["keys"])
    for r in meta.get("earlier_runs", []):
        keys += [k for k in r.get("values", {}) if k not in keys]
    return keys


def metrics_of(rows: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """The metrics present, the watched platen's (summary.json's watched_platen)."""
    w = next((r["watched_platen"] for r in rows if r.get("watched_platen") is not None), None)
    out = []
    for key, label in METRICS:
        if "{w}" in key and w is None:
            continue
        k = key.format(w=w)
        if any(isinstance(r.get(k), (int, float)) for r in rows):
            out.append((k, label))
    return out


def _number(v: Any) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else math.nan


def groups(rows: list[dict[str, Any]], keys: list[str]) -> dict[tuple[str, ...], list[dict[str, Any]]]:
    """The ok runs by the values of the varied keys (the seed aside)."""
    out: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("status") == "ok":
            out.setdefault(tuple(_exact(r.get(k)) for k in keys), []).append(r)
    return out


def describe(values: list[float]) -> dict[str, Any]:
    """n, mean, std (sample, ddof 1; null for one value), min and max of the finite values."""
    x = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if len(x) == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    return {"n": int(len(x)), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1 else None,
            "min": float(x.min()), "max": float(x.max())}


def weibull_fit(strengths: list[float]) -> dict[str, Any] | None:
    """Two-parameter Weibull fit (maximum likelihood, location 0,
    scipy.stats.weibull_min): P(failure at ≤ σ) = 1 − exp(−(σ/σ0)^m).
    Gives the modulus m and the scale σ0 (the strength's unit); None below
    WEIBULL_MIN values or without scatter (all equal: m is unbounded)."""
    from scipy import stats

    x = np.array([v for v in strengths if math.isfinite(v) and v > 0], dtype=float)
    if len(x) < WEIBULL_MIN or np.ptp(x) <= 1e-12 * np.abs(x).max():
        return None
    m, _, scale = stats.weibull_min.fit(x, floc=0)
    return {"n": int(len(x)), "modulus": float(m), "scale": float(scale)}


def summary(folder: str | Path) -> dict[str, Any]:
    """The summary table and the Weibull fits, as data."""
    meta, rows = read_campaign(folder)
    keys = [k for k in keys_of(meta) if k != "scenario.seed"]
    metrics = metrics_of(rows)
    table, fits = [], []
    strength = metrics[0][0] if metrics and metrics[0][0].endswith("peak_force_N") else None
    for g, members in groups(rows, keys).items():
        table.append({"group": dict(zip(keys, g)), "runs": len(members),
                      **{m: describe([_number(r.get(m)) for r in members]) for m, _ in metrics}})
        if strength is not None:
            fit = weibull_fit([_number(r.get(strength)) for r in members])
            if fit is not None:
                fits.append({"group": dict(zip(keys, g)), "metric": strength, **fit})
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return {"name": meta["spec"]["name"], "keys": keys, "metrics": metrics, "counts": counts, "table": table,
            "weibull": fits, "strength": strength}


def report(folder: str | Path) -> str:
    """``grainlink campaign report DIR``: redraws campaign.png and returns
    the summary table (mean, std, min, max by group) and the Weibull fits."""
    s = summary(folder)
    write_figure(folder)
    out = [f"# {s['name']}: " + ", ".join(f"{v} {k}" for k, v in sorted(s["counts"].items()))]
    for m, label in s["metrics"]:
        header = [*s["keys"], "runs", "mean", "std", "min", "max"]
        rows = [[*g["group"].values(), str(g[m]["n"]), *(_text(g[m][x]) for x in ("mean", "std", "min", "max"))]
                for g in s["table"]]
        out += ["", f"## {label}: {m}", _aligned(header, rows)]
    if s["weibull"]:
        out += ["", f"## Weibull fit of {s['strength']} over replicates (P = 1 - exp(-(F/F0)^m))",
                _aligned([*s["keys"], "runs", "modulus m", "scale F0 (N)"],
                         [[*f["group"].values(), str(f["n"]), f"{f['modulus']:.4g}", f"{f['scale']:.6g}"] for f in s["weibull"]])]
    elif s["strength"]:
        out += ["", f"(no Weibull fit: it needs {WEIBULL_MIN} or more ok replicates of a group with scatter in {s['strength']})"]
    out += ["", f"figure: {Path(folder) / 'campaign.png'}"]
    return "\n".join(out)


def _positions(values: list[Any]) -> tuple[np.ndarray, list[str] | None]:
    """x positions of a key's values: the numbers themselves, or the index
    of each distinct value (with its label) for anything else."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    labels = sorted({_text(v) for v in values})
    return np.array([labels.index(_text(v)) for v in values], dtype=float), labels


def write_figure(folder: str | Path) -> Path:
    """campaign.png: each metric (rows) against each varied key (columns),
    every ok run a dot, the mean over the runs of a value with its standard
    deviation; without a varied key, each metric's distribution over the
    replicates."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from grainlink.io import save_figure

    folder = Path(folder)
    meta, rows = read_campaign(folder)
    ok = [r for r in rows if r.get("status") == "ok"]
    keys = [k for k in keys_of(meta) if k != "scenario.seed"][:6]
    metrics = metrics_of(ok) or [("wall_s", "wall time (s)")]
    cols = max(1, len(keys))
    fig, axes = plt.subplots(len(metrics), cols, figsize=(3.4 * cols + 0.6, 2.6 * len(metrics) + 0.6), squeeze=False)
    for i, (m, label) in enumerate(metrics):
        y = np.array([_number(r.get(m)) for r in ok])
        for j in range(cols):
            ax = axes[i][j]
            ax.grid(alpha=0.3)
            if not keys:
                ax.hist(y[np.isfinite(y)], bins=max(5, int(np.sqrt(max(1, len(y))))), color="tab:blue", alpha=0.8)
                ax.set_xlabel(label)
                ax.set_ylabel("runs")
                continue
            x, labels = _positions([r.get(keys[j]) for r in ok])
            ax.plot(x, y, "o", ms=4, alpha=0.5, color="tab:blue", label="runs")
            ux = np.unique(x[np.isfinite(x)])
            means = [np.nanmean(y[x == u]) if np.isfinite(y[x == u]).any() else np.nan for u in ux]
            stds = [np.nanstd(y[x == u]) if np.isfinite(y[x == u]).sum() > 1 else 0.0 for u in ux]
            ax.errorbar(ux, means, yerr=stds, fmt="s-", ms=4, color="tab:red", lw=1, capsize=3, label="mean ± std")
            if labels is not None:
                ax.set_xticks(range(len(labels)), labels, rotation=30, fontsize=7)
            elif len(ux) <= 8:
                ax.set_xticks(ux, [_text(int(u) if float(u).is_integer() and abs(u) < 2**53 else float(u)) for u in ux], fontsize=8)
            if i == len(metrics) - 1:
                ax.set_xlabel(keys[j])
            if j == 0:
                ax.set_ylabel(label)
            if i == 0 and j == 0:
                ax.legend(fontsize=7)
    fig.suptitle(f"{meta['spec']['name']}: {len(ok)} runs ok of {len(rows)}")
    fig.tight_layout()
    path = save_figure(fig, folder / "campaign.png")
    plt.close(fig)
    return path
