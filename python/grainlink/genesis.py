"""Material genesis: the ``compacted`` sample generator (docs/material-tests.md).

Discs with a size distribution — uniform in [radius_min, radius], log-normal
(median ``radius_median``, ``sigma`` the standard deviation of ln r,
truncated to [radius_min, radius]) or a ``table`` of radii and mass
fractions — placed at random in a region (a rectangle ``width`` × ``height``,
a disc of ``diameter``, a polygon of ``vertices``), compacted isotropically
by radius expansion to ``confining_stress`` with friction off (the engine's
``genesis`` module), then bonded at every contact: every pair whose gap
|C_iC_j| − (R_i + R_j) is below ``gap_tolerance``, overlapping pairs
included. Deterministic from ``scenario.seed``.

``CompactedKeys`` holds the scenario keys (the ``[sample]`` table inherits
them); ``build(section, seed, base)`` makes the sample; ``load_sample(path)``
reads a SAMPLE.toml or a folder written by ``grainlink sample``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Callable, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from grainlink._core import InputError
from grainlink.sample import Sample

if TYPE_CHECKING:
    from grainlink.scenario import SampleSection, Strict

#: draw(rng, n): n radii (m) drawn from a size distribution.
Draw = Callable[[np.random.Generator, int], np.ndarray]

#: Packing fraction of a dense random packing of frictionless discs in 2D,
#: about 0.84 (O'Hern et al., Phys. Rev. E 68, 011306, 2003); the count of
#: discs is chosen so that they fill this fraction of the region at their
#: drawn sizes (the wall layer, looser, is allowed for below).
PACKING_FRACTION = 0.84
#: Relative tolerance of the stress reached (mean and wall stress).
STRESS_TOLERANCE = 0.02
#: Overlap ratio of the last compaction stage: contact stiffness
#: k_n = confining_stress / OVERLAP_RATIO (Pa), mean overlap ≈ 2e-4 r.
OVERLAP_RATIO = 1e-4
#: Kinetic over elastic energy below which the packing is static.
KINETIC_RATIO = 1e-2
#: Most vertices of a polygon region.
MAX_VERTICES = 256

_Vec = Annotated[list[float], Field(min_length=2, max_length=2)]
_Row = Annotated[list[float], Field(min_length=2, max_length=2)]


class CompactedKeys(BaseModel):
    """The ``[sample]`` keys of generator ``compacted`` (with ``width``,
    ``radius_min``, ``radius``, ``gap_tolerance``, ``length`` shared with the
    other generators)."""

    model_config = ConfigDict(extra="forbid", validate_default=True, strict=True, allow_inf_nan=False)

    shape: Literal["rectangle", "disc", "polygon"] = Field(
        "rectangle", description="compacted: the region: rectangle (width, height), disc (diameter) or polygon (vertices).")
    height: Optional[Annotated[float, Field(ge=1e-9, le=1e6)]] = Field(None, description="compacted, rectangle: height (m).")
    diameter: Optional[Annotated[float, Field(ge=1e-9, le=1e6)]] = Field(None, description="compacted, disc: diameter (m).")
    vertices: Optional[Annotated[list[_Vec], Field(min_length=3, max_length=MAX_VERTICES)]] = Field(
        None, description=f"compacted, polygon: vertices [x, y] (m) in order, a simple polygon, 3 to {MAX_VERTICES}.")
    distribution: Literal["uniform", "lognormal", "table"] = Field(
        "uniform", description="compacted: the size distribution: uniform in [radius_min, radius], lognormal "
                               "(radius_median, sigma; truncated to [radius_min, radius]) or table.")
    radius_median: Optional[Annotated[float, Field(ge=1e-9, le=1e6)]] = Field(
        None, description="compacted, lognormal: median radius e^μ (m); default sqrt(radius_min × radius).")
    sigma: float = Field(0.25, gt=0, le=3, description="compacted, lognormal: standard deviation σ of ln r.")
    table: Optional[Union[str, Annotated[list[_Row], Field(min_length=1, max_length=10_000)]]] = Field(
        None, description="compacted, table: radii and mass fractions, inline [[radius_m, mass_fraction], ...] or a CSV "
                          "with columns radius_m,mass_fraction (path relative to the scenario file).")
    confining_stress: float = Field(1e5, gt=0, le=1e10, description="compacted: the isotropic stress of the compaction (Pa).")


@dataclass
class CompactedSample(Sample):
    """A :class:`Sample` with the report of its genesis (``report``, the
    content of sample.json; see :func:`grainlink.sample_report.report`)."""

    report: dict[str, Any] | None = None


def _bad(key: str, msg: str) -> InputError:
    return InputError(f"invalid scenario key sample.{key}: {msg}")


# -- the region ----------------------------------------------------------------
def _segments_cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(K, K) whether edge a (p[a] → q[a]) and edge b properly intersect or touch."""
    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        sign: np.ndarray = np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
        return sign
    P, Q = p[:, None, :], q[:, None, :]
    R, S = p[None, :, :], q[None, :, :]
    d1, d2, d3, d4 = orient(R, S, P), orient(R, S, Q), orient(P, Q, R), orient(P, Q, S)
    collinear = (d1 == 0) & (d2 == 0)
    boxes = np.ones_like(collinear)
    for c in (0, 1):
        boxes &= (np.minimum(P[..., c], Q[..., c]) <= np.maximum(R[..., c], S[..., c])) & \
                 (np.minimum(R[..., c], S[..., c]) <= np.maximum(P[..., c], Q[..., c]))
    crossing: np.ndarray = (d1 * d2 <= 0) & (d3 * d4 <= 0) & (~collinear | boxes)
    return crossing


def region_of(s: SampleSection) -> dict[str, Any]:
    """The region of a ``[sample]`` section: {"shape", "vertices" (K, 2) or
    None, "disc" (x, y, R) or None, "area_m2", "perimeter_m"}, every key checked."""
    def need(key: str) -> Any:
        v = getattr(s, key)
        if v is None:
            raise _bad(key, f"shape '{s.shape}' needs sample.{key} (m)")
        return v

    if s.shape == "rectangle":
        w, h = need("width"), need("height")
        v = np.array([(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)])
        inscribed = 0.5 * min(w, h)
        small = ("width" if w <= h else "height", min(w, h))
        out = {"shape": "rectangle", "width_m": w, "height_m": h, "vertices": v, "disc": None}
    elif s.shape == "disc":
        d = need("diameter")
        inscribed, small = 0.5 * d, ("diameter", d)
        out = {"shape": "disc", "diameter_m": d, "vertices": None, "disc": (0.5 * d, 0.5 * d, 0.5 * d)}
    else:
        v = np.asarray(need("vertices"), dtype=float)
        if np.any(np.abs(v) > 1e6):
            raise _bad("vertices", "expected coordinates within ±1e6 m")
        k = len(v)
        edges = np.roll(v, -1, axis=0) - v
        if np.any(np.hypot(edges[:, 0], edges[:, 1]) == 0):
            raise _bad("vertices", "two consecutive vertices are the same point; expected a simple polygon")
        cross = _segments_cross(v, np.roll(v, -1, axis=0))
        a, b = np.triu_indices(k, 2)
        adjacent = (b - a == k - 1)
        bad = cross[a, b] & ~adjacent
        if bad.any():
            i, j = int(a[bad][0]), int(b[bad][0])
            raise _bad("vertices", f"edges {i} and {j} cross; expected a simple polygon (no edge crossing another)")
        inscribed = _inscribed_radius(v)
        small = ("vertices", None)
        out = {"shape": "polygon", "vertices": v, "disc": None}
    if out["vertices"] is not None:
        x, y = out["vertices"][:, 0], out["vertices"][:, 1]
        out["area_m2"] = float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        e = np.roll(out["vertices"], -1, axis=0) - out["vertices"]
        out["perimeter_m"] = float(np.hypot(e[:, 0], e[:, 1]).sum())
    else:
        r = out["disc"][2]
        out["area_m2"], out["perimeter_m"] = float(np.pi * r * r), float(2 * np.pi * r)
    if inscribed < s.radius:
        key, value = small
        what = f"got {value}" if value is not None else f"its largest inscribed circle has a radius of about {inscribed:.3g} m"
        raise _bad(key, f"{what}: the region is too small for one disc of sample.radius = {s.radius} m "
                        "(expected room for at least a disc of the largest radius)")
    return out


def _inscribed_radius(v: np.ndarray) -> float:
    """The largest distance from a point inside the polygon to its boundary,
    on a 128 × 128 grid of the bounding box (to a cell's size)."""
    from matplotlib.path import Path as Polygon

    lo, hi = v.min(axis=0), v.max(axis=0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 128), np.linspace(lo[1], hi[1], 128))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts = pts[Polygon(v).contains_points(pts)]
    if len(pts) == 0:
        return 0.0
    a, e = v, np.roll(v, -1, axis=0) - v
    t = np.clip(((pts[:, None, :] - a[None]) * e[None]).sum(-1) / (e * e).sum(-1)[None], 0, 1)
    d = np.linalg.norm(pts[:, None, :] - (a[None] + t[..., None] * e[None]), axis=-1).min(axis=1)
    return float(d.max())


# -- the sizes -----------------------------------------------------------------
def _table(s: SampleSection, base: Path) -> tuple[np.ndarray, np.ndarray]:
    """Radii (m) and mass fractions of sample.table, checked."""
    if s.table is None:
        raise _bad("table", "distribution 'table' needs sample.table: [[radius_m, mass_fraction], ...] or a CSV path")
    if isinstance(s.table, str):
        from grainlink.scenario import _csv_number, _read_csv

        path = base / s.table
        rows = _read_csv(path, "sample.table", ["radius_m", "mass_fraction"])
        r = np.array([_csv_number(path, "sample.table", x, "radius_m", float) for x in rows])
        f = np.array([_csv_number(path, "sample.table", x, "mass_fraction", float) for x in rows])
    else:
        r, f = np.array([x[0] for x in s.table], dtype=float), np.array([x[1] for x in s.table], dtype=float)
    if np.any(r < s.radius_min) or np.any(r > s.radius):
        k = int(np.flatnonzero((r < s.radius_min) | (r > s.radius))[0])
        raise _bad("table", f"row {k}: radius {r[k]} m, expected radii within [sample.radius_min, sample.radius] = "
                            f"[{s.radius_min}, {s.radius}] m")
    if np.any(f < 0) or np.any(f > 1):
        k = int(np.flatnonzero((f < 0) | (f > 1))[0])
        raise _bad("table", f"row {k}: mass fraction {f[k]}, expected a fraction from 0 to 1")
    if abs(f.sum() - 1.0) > 1e-6:
        raise _bad("table", f"the mass fractions sum to {f.sum():.9g}, expected 1 (within 1e-6)")
    return r, f


def size_law(s: SampleSection, base: Path = Path(".")) -> tuple[Draw, float]:
    """(draw(rng, n) → n radii (m), the mean disc area E[πr²] (m²)) of the
    section's distribution, its keys checked."""
    from scipy import stats

    lo, hi = s.radius_min, s.radius
    if lo > hi:
        raise _bad("radius_min", f"got {lo}, expected at most sample.radius = {hi} (m)")
    if s.distribution == "uniform":
        return (lambda rng, n: lo + (hi - lo) * rng.random(n)), np.pi * (lo * lo + lo * hi + hi * hi) / 3.0
    if s.distribution == "lognormal":
        median = np.sqrt(lo * hi) if s.radius_median is None else s.radius_median
        mu, sig = np.log(median), s.sigma
        a, b = stats.norm.cdf((np.log(lo) - mu) / sig), stats.norm.cdf((np.log(hi) - mu) / sig)
        if not b - a > 1e-9:
            raise _bad("radius_median", f"got {median} m with sigma = {sig}: the log-normal puts no mass in [radius_min, radius] "
                                        f"= [{lo}, {hi}] m; expected a median within reach of that range")

        def draw(rng: np.random.Generator, n: int) -> np.ndarray:
            # Inverse transform of the truncated law: exact, no rejection.
            radii: np.ndarray = np.clip(np.exp(mu + sig * stats.norm.ppf(a + (b - a) * rng.random(n))), lo, hi)
            return radii

        probe = draw(np.random.default_rng(0), 20_000)
        return draw, float(np.pi * np.mean(probe * probe))
    r, f = _table(s, base)
    number = f / r**2  # mass ∝ πr²L at one density: number fraction ∝ f / r²
    number = number / number.sum()
    return (lambda rng, n: r[rng.choice(len(r), size=n, p=number)]), float(np.pi * np.dot(number, r * r))


def _packing_estimate(region: dict[str, Any], mean_radius: float) -> float:
    """Packing fraction expected in the region: PACKING_FRACTION in the bulk,
    a layer of half a radius along the walls about half as dense (measured:
    2 000 to 10 000 discs in squares, scale factors within 1%)."""
    return PACKING_FRACTION * max(0.3, 1.0 - 0.25 * mean_radius * region["perimeter_m"] / region["area_m2"])


# -- building ------------------------------------------------------------------
def build(s: SampleSection, seed: int, base: Path = Path(".")) -> CompactedSample:
    """The compacted sample of a ``[sample]`` section (``generator =
    "compacted"``) and its report; InputError naming the key if a key is bad."""
    from grainlink import _core
    from grainlink.sample_report import report
    from grainlink.scenario import MAX_GRAINS

    t0 = time.perf_counter()
    region = region_of(s)
    draw, mean_area = size_law(s, base)
    mean_radius = float(np.sqrt(mean_area / np.pi))
    want = _packing_estimate(region, mean_radius) * region["area_m2"]
    estimate = want / mean_area
    if estimate > MAX_GRAINS:
        raise _bad({"rectangle": "width", "disc": "diameter", "polygon": "vertices"}[region["shape"]],
                   f"the region holds about {estimate:.3g} discs of these sizes, expected at most {MAX_GRAINS:.0e} "
                   "(a smaller region or larger discs)")
    rng = np.random.default_rng(seed)
    chunks, total = [], 0.0
    while total < want:
        c = draw(rng, max(16, int(1.1 * (want - total) / mean_area) + 16))
        chunks.append(c)
        total += float(np.pi * np.sum(c * c))
    radii = np.concatenate(chunks)
    n = max(1, int(np.searchsorted(np.cumsum(np.pi * radii * radii), want)) + 1)
    radii = np.ascontiguousarray(radii[:n])
    vertices = region["vertices"] if region["vertices"] is not None else np.zeros((0, 2))
    disc = region["disc"] if region["disc"] is not None else (0.0, 0.0, 0.0)
    try:
        pos, rad, source, info = _core.compact(radii, np.ascontiguousarray(vertices, dtype=float), (float(disc[0]), float(disc[1]), float(disc[2])),
                                               float(s.confining_stress), int(seed), STRESS_TOLERANCE, OVERLAP_RATIO, KINETIC_RATIO)
    except InputError as e:
        raise InputError(f"invalid scenario key sample.confining_stress: {e}") from None
    import json

    info = json.loads(info)
    pairs = _core.find_pairs(pos, rad, float(s.gap_tolerance)).astype(np.int64)  # gap < gap_tolerance, overlaps included
    ids = np.arange(1, len(pos) + 1, dtype=np.uint64)
    bonds = np.column_stack([np.arange(1, len(pairs) + 1, dtype=np.uint64), ids[pairs[:, 0]], ids[pairs[:, 1]]]) if len(pairs) else None
    sample = CompactedSample(positions=pos, radii=rad, ids=ids, bonds=np.zeros((0, 3), np.uint64) if bonds is None else bonds)
    sample.report = report(sample, s, region=region, compaction=info, drawn=radii[source], seed=seed,
                           wall_time_s=time.perf_counter() - t0)
    return sample


# -- reading a sample back -----------------------------------------------------
def sample_file_model() -> type[Strict]:
    """The pydantic model of a SAMPLE.toml: ``[sample]`` (any generator) and
    optionally ``[scenario]`` (seed, name)."""
    from grainlink.scenario import SampleSection, ScenarioInfo, Strict

    class SampleFile(Strict):
        scenario: ScenarioInfo = Field(default_factory=ScenarioInfo)
        sample: SampleSection = Field(default_factory=SampleSection)

    return SampleFile


def read_sample_file(path: str | Path) -> Any:
    """The validated content of a SAMPLE.toml (InputError naming the key)."""

    from pydantic import ValidationError

    from grainlink.inputs import read_toml
    from grainlink.scenario import _explain

    path = Path(path)
    data = read_toml(path, "sample file")
    if "sample" not in data:
        raise InputError(f"invalid sample file {path}: no [sample] table, expected one (with the keys of a scenario's [sample])")
    try:
        return sample_file_model().model_validate(data)
    except ValidationError as e:
        raise InputError(f"{_explain(e)} (in {path})") from None


def sample_from_file(path: str | Path) -> CompactedSample:
    """The sample a SAMPLE.toml describes (any generator), with its report
    as ``.report`` (a compacted one's, or the plain one of any sample)."""
    from grainlink.sample_report import report
    from grainlink.scenario import Scenario, ScenarioModel

    path = Path(path)
    model = read_sample_file(path)
    sc = Scenario.__new__(Scenario)  # only the sample is built: no laws, platens or engine
    sc.model, sc.base, sc.source = ScenarioModel(scenario=model.scenario, sample=model.sample), path.parent, str(path)
    sample = sc._build_sample()
    if isinstance(sample, CompactedSample) and sample.report is not None:
        return sample
    # Any other generator: the plain report of the sample.
    plain = CompactedSample(**{k: getattr(sample, k) for k in ("positions", "radii", "ids", "bonds", "materials")})
    plain.report = report(plain, model.sample, seed=model.scenario.seed)
    return plain


def folder_keys(path: Path, what: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The sample.json of a folder written by ``grainlink sample`` ({} if it
    has none) and the ``[sample]`` keys that read it back with the ``file``
    generator: grains, bonds (paths under ``path``), and the folder's gap
    tolerance, length and overlap tolerance."""
    import json

    grains, bonds, meta = path / "grains.csv", path / "bonds.csv", path / "sample.json"
    if not grains.is_file():
        raise InputError(f"invalid {what}: folder {path} holds no grains.csv, expected a folder written by "
                         "`grainlink sample` (grains.csv, bonds.csv, sample.json)")
    info: dict[str, Any] = {}
    if meta.is_file():
        try:
            info = json.loads(meta.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise InputError(f"invalid {what}: {meta} is not JSON ({e})") from None
    sample: dict[str, Any] = {"grains": str(grains), "bonds": str(bonds) if bonds.is_file() else "none"}
    if isinstance(info.get("gap_tolerance_m"), (int, float)):
        sample["gap_tolerance"] = float(info["gap_tolerance_m"])
    if isinstance(info.get("length_m"), (int, float)):
        sample["length"] = float(info["length_m"])
    if isinstance(info.get("largest_overlap_m"), (int, float)):
        # A compacted sample's grains overlap by what the compaction left
        # (docs/material-tests.md): allow that much, not the default 1e-6 m.
        sample["overlap_tolerance"] = max(1e-6, 1.01 * float(info["largest_overlap_m"]))
    return info, sample


def load_sample(path: str | Path) -> CompactedSample:
    """A sample from a SAMPLE.toml (built) or a folder written by ``grainlink
    sample`` (its grains.csv and bonds.csv read by the ``file`` generator,
    with the folder's gap tolerance and length from sample.json, which is
    its ``.report``). For the
    ``--sample`` option of the commands; InputError with a clear message."""
    from grainlink.scenario import Scenario

    path = Path(path)
    if path.is_dir():
        if not (path / "grains.csv").is_file():
            raise InputError(f"invalid --sample: folder {path} holds no grains.csv, expected a folder written by "
                             "`grainlink sample` (grains.csv, bonds.csv, sample.json) or a SAMPLE.toml")
        info, sample = folder_keys(path, "--sample")
        sample = {"generator": "file", **{k: (Path(v).name if k in ("grains", "bonds") and v != "none" else v)
                                          for k, v in sample.items()}}
        read = Scenario.from_dict({"sample": sample}, path, str(path)).sample
        back = CompactedSample(**{k: getattr(read, k) for k in ("positions", "radii", "ids", "bonds", "materials")})
        back.report = info or None  # the folder's sample.json, as written
        return back
    if path.suffix.lower() == ".toml" or path.is_file():
        return sample_from_file(path)
    raise InputError(f"invalid --sample: {path} does not exist, expected a SAMPLE.toml or a folder written by `grainlink sample`")
