"""The ``grainlink`` command line. Bad input exits with code 2 and a message
naming the field, the value and what was expected; nothing is written."""

from __future__ import annotations

import os
import sys
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, Optional

import typer

import grainlink
from grainlink._core import InputError, SimulationError

if TYPE_CHECKING:
    from collections.abc import Iterable

    from grainlink.material_settings import TestResult
    from grainlink.materials import BondMaterial
    from grainlink.outdir import OutputFolder
    from grainlink.scenario import Scenario

app = typer.Typer(
    name="grainlink",
    help="Discrete element simulation of cohesive granular media (bonded discs, rupture, contact, friction). SI units.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


# The laws and criteria offered come from the law registry (grainlink.laws,
# built from the engine's schema): a new law appears here by itself.
if TYPE_CHECKING:  # str enums whose members are the registry's types, made below at import
    class ContactLawName(str, Enum): ...
    class CriterionName(str, Enum): ...
    class BondLawName(str, Enum): ...
else:
    ContactLawName = Enum("ContactLawName", {t: t for t in grainlink.laws.types("contact_law")}, type=str)
    CriterionName = Enum("CriterionName", {t: t for t in grainlink.laws.types("criterion")}, type=str)
    BondLawName = Enum("BondLawName", {t: t for t in grainlink.laws.types("bond_law")}, type=str)
_DEFAULT_CONTACT_LAW = ContactLawName(grainlink.schema.engine_default("contact_law")["type"])
_DEFAULT_FRICTION = grainlink.schema.engine_default("friction.default")


def _version(value: bool) -> None:
    if value:
        typer.echo(f"grainlink {grainlink.__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """grainlink: bonded granular media by the discrete element method."""


class InstructionSetName(str, Enum):
    auto = "auto"
    baseline = "baseline"
    avx2 = "avx2"
    avx512 = "avx512"


def _contact_law(name: "ContactLawName", regularisation_velocity: Optional[float]) -> grainlink.laws.Law:
    """The contact law of --contact-law, with --regularisation-velocity for a
    law that has one (the paper's force–velocity form; refused with a law
    that has none, such as the elastic–frictional one)."""
    cls = next(c for c in grainlink.laws.by_family("contact_law") if c.type == name.value)
    if regularisation_velocity is None:
        return cls()
    if "regularisation_velocity" not in cls._fields:
        raise InputError(f"invalid --regularisation-velocity: got {regularisation_velocity}, but --contact-law {name.value} has no "
                         "regularisation velocity")
    if not (0 < regularisation_velocity < float("inf")):
        raise InputError(f"invalid --regularisation-velocity: got {regularisation_velocity}, expected a finite velocity > 0 (m/s)")
    return cls(regularisation_velocity=regularisation_velocity)


def _threads(threads: Optional[int]) -> Optional[int]:
    """--threads: None keeps the scenario's, 0 means one per core; more
    threads than cores is allowed (the same bits) but slow: warned."""
    if threads is None:
        return None
    if threads < 0:
        raise InputError(f"invalid --threads: got {threads}, expected a count ≥ 1, or 0 for one per core")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if threads == 0:
        return cores
    if threads > cores:
        typer.echo(f"grainlink: warning: --threads {threads} on {cores} cores: results are the same bits, "
                   f"but threads beyond the cores only slow the run (about {threads / cores:.0f}× here)", err=True)
    return threads


def _fail(e: Exception) -> NoReturn:
    """Exit 2 for bad input (nothing written); exit 3 for a run that went
    non-physical (SimulationError; what was written so far is valid)."""
    if isinstance(e, SimulationError):
        typer.echo(f"grainlink: diverged: {e}", err=True)
        raise typer.Exit(code=3)
    typer.echo(f"grainlink: error: {e}", err=True)
    raise typer.Exit(code=2)


# -- output folders and progress bars (grainlink.outdir has the rules) ---------
_OVERWRITE_HELP = "Replace --out if it holds files: the new outputs are written beside it and swapped in at the end."


def _out_folder(out: Path, overwrite: bool, inputs: Iterable[str | os.PathLike[str] | None] = ()) -> OutputFolder:
    """--out checked up front (exit 2, nothing written, if refused)."""
    from grainlink.outdir import output_folder

    try:
        return output_folder(out, overwrite, inputs=inputs)
    except InputError as e:
        _fail(e)


def _shown(files: dict[str, Any], written: Path, folder: OutputFolder) -> dict[str, Any]:
    """Paths written into ``written`` as they are once swapped into --out."""
    return {k: folder.shown / Path(p).relative_to(written) for k, p in files.items()}


def _diverged_curve(e: SimulationError, folder: OutputFolder, title: str) -> NoReturn:
    """compress: the curve up to the divergence written, then exit 3."""
    from grainlink.compression import write_compression

    typer.echo(f"grainlink: diverged: {e}", err=True)
    if getattr(e, "result", None) is not None:
        with folder.writing() as d:
            write_compression(getattr(e, "result"), d, title)
        typer.echo(f"grainlink: the curve up to the divergence is in {folder.shown} (summary.json status diverged)", err=True)
    raise typer.Exit(code=3)


def _redraw(bar: Any, every: float = 0.1) -> None:
    """Redraws a tqdm bar at most every ``every`` s."""
    import time

    now = time.monotonic()
    if now - getattr(bar, "_grainlink_drawn", 0.0) >= every:
        bar._grainlink_drawn = now
        bar.refresh()


@app.command()
def compress(
    out: Path = typer.Option(..., "--out", help="Folder to write curve.csv, summary.json and curve.png into."),
    defect: Optional[int] = typer.Option(None, "--defect", help="Disc number (1-33) to remove; the paper used 12, 13, 18, 19."),
    platen_friction: float = typer.Option(_DEFAULT_FRICTION, "--platen-friction", help="Friction coefficient μ between grains and platens."),
    grain_friction: float = typer.Option(_DEFAULT_FRICTION, "--grain-friction", help="Friction coefficient μ between grains."),
    speed: float = typer.Option(0.01, "--speed", help="Velocity of the upper platen (m/s)."),
    contact_law: ContactLawName = typer.Option(_DEFAULT_CONTACT_LAW, "--contact-law", help="The contact law, by its type, with its default parameters (grainlink.laws)."),
    regularisation_velocity: Optional[float] = typer.Option(None, "--regularisation-velocity", "--friction-velocity", help="viscous_coulomb: the regularisation velocity v_reg (m/s) below which friction grows linearly with the sliding velocity (default: the law's; --friction-velocity is the same option)."),
    local_damping: float = typer.Option(0.7, "--local-damping", help="Local damping coefficient α of grain motion, in [0, 1) (compress's default 0.7, as PFC's)."),
    max_displacement: float = typer.Option(2e-3, "--max-displacement", help="Stop at this platen travel (m) if ruin has not come."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """Compress the paper's 33-disc sample between rigid platens at constant
    velocity until ruin (force below 20% of its peak after a rupture)."""
    from grainlink.compression import CompressionSettings, compress as run_compression, write_compression

    try:
        sample = grainlink.samples.delenne2002(defect)
        law = _contact_law(contact_law, regularisation_velocity)
        settings = CompressionSettings(
            speed=speed,
            platen_friction=platen_friction,
            grain_friction=grain_friction,
            contact_law=law,
            local_damping=local_damping,
            max_displacement=max_displacement,
        )
        settings.check()
        folder = _out_folder(out, overwrite)
        bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=round(max_displacement * 1e6), unit="µm", desc="platen travel", file=sys.stderr)

        def progress(d: float, f: float, b: int) -> None:
            if bar is not None:
                bar.n = round(d * 1e6)
                bar.set_postfix(force=f"{f / 1e3:.2f} kN", broken=b, refresh=False)
                _redraw(bar)

        try:
            result = run_compression(sample, settings, progress=progress)
        finally:
            if bar is not None:
                bar.close()
    except SimulationError as e:
        _diverged_curve(e, folder, f"delenne2002, defect {defect}, diverged" if defect else "delenne2002, diverged")
    except InputError as e:
        _fail(e)
    title = f"delenne2002, defect {defect}" if defect else "delenne2002, intact"
    with folder.writing() as d:
        paths = _shown(write_compression(result, d, title), d, folder)
    s = result.summary
    typer.echo(
        f"{title}: peak {s['peak_force_N']:.1f} N at {s['displacement_at_peak_m'] * 1e3:.4f} mm, "
        f"initial stiffness {s['stiffness_N_per_m']:.4e} N/m, {s['broken_bonds']}/{s['bonds']} bonds broken, "
        f"{s['steps']} steps in {s['wall_time_s']:.2f} s"
    )
    for name, p in paths.items():
        typer.echo(f"  {name}: {p}")


class Mode(str, Enum):
    traction = "traction"
    compression = "compression"
    shear = "shear"
    torque = "torque"


def _material(path: Optional[Path]) -> BondMaterial:
    from grainlink.materials import BondMaterial

    return BondMaterial.load(path) if path is not None else BondMaterial()


@app.command()
def doublet(
    mode: Mode = typer.Argument(..., help="traction, compression, shear or torque."),
    out: Path = typer.Option(..., "--out", help="Folder to write curve.csv, summary.json and curve.png into."),
    material: Optional[Path] = typer.Option(None, "--material", help="Material file (TOML), e.g. from grainlink calibrate. Default: the paper's."),
    max_displacement: Optional[float] = typer.Option(None, "--max-displacement", help="Stop at this displacement (m, rad for torque); compression default: 5 × the traction threshold's force."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """A virtual doublet test (the paper's Figs. 3-4): two bonded cylinders,
    one held, the other driven at controlled velocity until rupture."""
    from grainlink import lab
    from grainlink.lab_outputs import write_doublet

    try:
        mat = _material(material)
        folder = _out_folder(out, overwrite, inputs=[material])
        result = lab.doublet(mode.value, mat, max_displacement=max_displacement)
    except (InputError, SimulationError) as e:
        _fail(e)
    with folder.writing() as d:
        files = _shown(write_doublet(result, mat, d), d, folder)
    unit = ("N·m/rad", "N·m") if mode is Mode.torque else ("N/m", "N")
    th = "no rupture" if result.threshold is None else f"threshold {result.threshold:.6g} {unit[1]}"
    typer.echo(f"doublet {mode.value}: slope {result.slope:.6g} {unit[0]}, {th}")
    for name, p in files.items():
        typer.echo(f"  {name}: {p}")


@app.command()
def envelope(
    out: Path = typer.Option(..., "--out", help="Folder to write points.csv, summary.json and envelope.png into."),
    material: Optional[Path] = typer.Option(None, "--material", help="Material file (TOML). Default: the paper's."),
    criterion: Optional[CriterionName] = typer.Option(None, "--criterion", help="Use this criterion with the material's strengths instead of the material's own."),
    paths: int = typer.Option(36, "--paths", help="Proportional paths per section (three sections), plus as many spread in space."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """The rupture envelope (the paper's Fig. 5): the doublet loaded along many
    proportional paths in (d_n, d_t, γ), its rupture loads over the analytic
    surface of the criterion."""
    from grainlink import lab
    from grainlink.lab_outputs import write_envelope

    try:
        mat = _material(material)
        if criterion is not None:
            mat.criterion = grainlink.laws.with_strengths(criterion.value, mat.criterion)
        if paths < 4:
            raise InputError(f"invalid --paths: got {paths}, expected at least 4")
        folder = _out_folder(out, overwrite, inputs=[material])
        points, labels = lab.envelope(mat, per_section=paths, spatial=paths)
    except (InputError, SimulationError) as e:
        _fail(e)
    with folder.writing() as d:
        r = write_envelope(points, labels, mat, d)
        r["files"] = _shown(r["files"], d, folder)
    typer.echo(f"envelope ({mat.criterion.type}): {r['summary']['points']} rupture points, largest relative distance "
               f"from the surface {r['summary']['max_relative_distance']:.2e}")
    for name, p in r["files"].items():
        typer.echo(f"  {name}: {p}")


@app.command()
def calibrate(
    measurements: Path = typer.Argument(..., help="Folder with traction/, compression/, shear/, torque/, one CSV per trial."),
    out: Path = typer.Option(..., "--out", help="Folder to write material.toml, calibration.json and the report into."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """Fit a bond material to measured doublet curves: the elastic slope and
    the threshold of each test type, averaged over the trials."""
    from grainlink.calibration import calibrate as fit
    from grainlink.lab_outputs import write_calibration

    folder = _out_folder(out, overwrite, inputs=[measurements])
    try:
        material, table, fits = fit(measurements, warn=lambda m: typer.echo(m, err=True))
    except (InputError, SimulationError) as e:
        _fail(e)
    with folder.writing() as d:
        files = _shown(write_calibration(material, table, fits, d, str(measurements)), d, folder)
    for test, row in table.items():
        th = "—" if row["threshold"] is None else f"{row['threshold']:.5g} ± {row['threshold_std']:.2g}"
        typer.echo(f"{test:12s} stiffness {row['stiffness']:.5g} ± {row['stiffness_std']:.2g}, threshold {th} ({row['trials']} trials)")
    for name, p in files.items():
        typer.echo(f"  {name}: {p}")


@app.command()
def fit(
    spec: Path = typer.Argument(..., help="Fit spec (TOML): [fit], [[fit.measured]], [parameters]; see docs/calibration.md."),
    out: Path = typer.Option(..., "--out", help="Folder to write fit.json, material.toml, the figures and the runs into."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler (tcp://HOST:PORT) to run the simulations on; default: a local cluster."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local cluster: worker processes, one run each at a time (default: the cores)."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP + " Without it, a folder holding a fit of the same spec is continued."),
) -> None:
    """Fit scenario parameters (bond law, criterion, any numeric key) to
    measured curves, with their uncertainty: the iterative Bayesian filter
    or Gaussian-process optimisation. The same command again continues a
    fit from the runs already done. Every simulation is a campaign run
    (docs/campaigns.md): on Dask, in runs/<run_id>/, listed in runs.parquet."""
    from grainlink.fit import Fit

    def progress(h: dict[str, Any]) -> None:
        spread = "" if h.get("spread") is None else f", spread {h['spread']:.3g}, T {h['temperature']:.3g}"
        typer.echo(f"  iteration {h['iteration']}: {h['simulations']} simulations, best misfit χ²/n {h['best_misfit']:.4g}{spread}",
                   err=True)

    try:
        result = Fit.load(spec).run(out, overwrite=overwrite, scheduler=scheduler, workers=workers, progress=progress,
                                    log=lambda m: typer.echo(m, err=True))
    except (InputError, SimulationError) as e:
        _fail(e)
    except KeyboardInterrupt:
        typer.echo(f"grainlink: interrupted; the runs done are kept in {out} (go on with the same command)", err=True)
        raise typer.Exit(code=130)
    s = result.summary
    typer.echo(f"{spec}: {result.method}, {result.samples.simulations} simulations, {result.iterations} iterations, "
               f"best misfit χ²/n {result.best_misfit(result.n_data):.4g}")
    for k, key in enumerate(result.keys):
        lo, hi = s["interval"][k]
        typer.echo(f"  {key}: {s['mean'][k]:.6g} ± {s['std'][k]:.3g} (95%: {lo:.6g} – {hi:.6g}), MAP {s['map'][k]:.6g}, "
                   f"identifiability {s['identifiability'][k]:.2f}")
    for note in result.notes:
        typer.echo(f"  note: {note}")
    typer.echo(f"  outputs in {out} (fit.json, material.toml, fit.png, posterior.png, convergence.png, runs/)")


def _drop_none(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _drop_none(v) for k, v in x.items() if v is not None}
    if isinstance(x, list):
        return [_drop_none(v) for v in x]
    return x


@app.command()
def check(scenario: Path = typer.Argument(..., help="Scenario file (TOML).")) -> None:
    """Validate a scenario (keys, types, ranges, files, geometry) without
    running it, and print it resolved with every default (unset keys left out)."""
    import tomli_w

    from grainlink.scenario import Scenario

    try:
        sc = Scenario.load(scenario)
    except InputError as e:
        _fail(e)
    what = f"a {sc.model.test.kind} test" if sc.model.test is not None else f"{len(sc.platen_list)} platens"
    _print(f"# {scenario}: valid; {len(sc.sample)} grains, {len(sc.sample.bonds)} bonds, {what}\n"
           + tomli_w.dumps(_drop_none(sc.resolved())))


@app.command()
def run(
    scenario: Path = typer.Argument(..., help="Scenario file (TOML)."),
    out: Path = typer.Option(..., "--out", help="Folder to write series.csv, events.csv, VTK snapshots, state.json, manifest.json and summary.json into."),
    restart: Optional[Path] = typer.Option(None, "--restart", help="Go on from a state.json written by an earlier run."),
    threads: Optional[int] = typer.Option(None, "--threads", help="Threads (default: the scenario's time.threads; 0: one per core)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """Run a scenario file. Ctrl-C stops cleanly: the files written describe
    what was finished, and state.json lets the run go on."""
    from grainlink.runner import run_scenario
    from grainlink.scenario import Scenario

    try:
        sc = Scenario.load(scenario)
        threads = _threads(threads)
        if sc.model.test is not None:
            return _run_test_scenario(sc, out, restart, threads, overwrite)
        results = run_scenario(sc, out, restart=restart, progress=not quiet, threads=threads, overwrite=overwrite)
    except SimulationError as e:
        typer.echo(f"grainlink: diverged: {e}; the outputs so far are in {out} (manifest.json status diverged)", err=True)
        raise typer.Exit(code=3)
    except InputError as e:
        _fail(e)
    except KeyboardInterrupt:
        typer.echo(f"grainlink: interrupted; files written to {out} (go on with: grainlink run {scenario} "
                   f"--restart {out / 'state.json'} --out {out})", err=True)
        raise typer.Exit(code=130)
    m = results.manifest
    typer.echo(f"{scenario}: {m['steps']} steps, t = {m['simulated_time_s']:.6g} s, stopped by {m['stopped_by']}, "
               f"{m['wall_time_s']:.2f} s wall; outputs in {out}")


@app.command()
def campaign(
    spec: Path = typer.Argument(..., metavar="SPEC", help="Campaign file (TOML); or the word report, then a campaign's folder."),
    folder: Optional[Path] = typer.Argument(None, metavar="[DIR]", help="report: the campaign's folder (its --out)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder of the campaign: runs/, runs.parquet, runs.csv, campaign.json, campaign.png. The same folder again goes on with what is left."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler (tcp://HOST:PORT); default: a local cluster."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local cluster: worker processes (default: the cores over --threads-per-run)."),
    threads_per_run: int = typer.Option(1, "--threads-per-run", help="Engine threads of each run (results are the same bits for any number)."),
    retry_failed: bool = typer.Option(False, "--retry-failed", help="Run again the runs that failed or diverged."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Check the file and print the table of runs; run nothing."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display."),
) -> None:
    """Run a campaign: a scenario over a grid or a design of parameters and
    seeds, on Dask (local worker processes, or any scheduler by address),
    resumable. `grainlink campaign report DIR` prints its summary table and
    redraws campaign.png."""
    from grainlink import campaign_report

    if str(spec) == "report" and not (spec.is_file() and folder is None):
        if folder is None:
            _fail(InputError("invalid grainlink campaign report: missing DIR, the folder of a campaign"))
        try:
            _print(campaign_report.report(folder))
        except InputError as e:
            _fail(e)
        return
    if folder is not None:
        _fail(InputError(f"invalid argument {folder}: grainlink campaign takes one campaign file (or: report DIR)"))
    try:
        c = grainlink.Campaign.load(spec)
        for w in c.spec.warnings:
            typer.echo(f"grainlink: warning: {w}", err=True)
        if dry_run:
            _print(campaign_report.plan_text(c))
            return
        if out is None:
            raise InputError("invalid --out: missing, expected the folder of the campaign (or --dry-run)")
        log = (lambda m: None) if quiet else (lambda m: typer.echo(f"grainlink: {m}", err=True))
        state = c.run(out, scheduler=scheduler, workers=workers, threads_per_run=threads_per_run,
                      retry_failed=retry_failed, progress=not quiet, log=log)
    except InputError as e:
        _fail(e)
    except KeyboardInterrupt:
        typer.echo(f"grainlink: interrupted; the runs done are in {out}/runs.parquet (go on with: grainlink campaign "
                   f"{spec} --out {out})", err=True)
        raise typer.Exit(code=130)
    n = state.counts()
    assert out is not None  # refused above without one
    typer.echo(f"{spec}: {len(c.runs)} runs, " + ", ".join(f"{v} {k}" for k, v in sorted(n.items()))
               + f"; table in {out / 'runs.parquet'}")
    bad = n.get("failed", 0) + n.get("diverged", 0)
    if bad:
        typer.echo(f"grainlink: {bad} of {sum(n.values())} runs failed or diverged (their rows say why); run them again "
                   "with --retry-failed", err=True)
        raise typer.Exit(code=3)


@app.command()
def bench(
    discs: int = typer.Option(10_000, "--discs", help="About how many discs (a square bonded hexagonal lattice)."),
    steps: int = typer.Option(2000, "--steps", help="Timed steps."),
    threads: int = typer.Option(1, "--threads", help="Threads."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object only."),
    instruction_set: InstructionSetName = typer.Option(
        "auto", "--instruction-set", help="Vector instructions of the bond loop: auto (the widest the processor has), baseline, avx2, avx512. Same bits on each."
    ),
    bond_law: BondLawName = typer.Option(
        BondLawName(grainlink.schema.engine_default("bond_law")["type"]), "--bond-law", help="The bonds' law, by its type, with its default parameters (grainlink.laws)."
    ),
) -> None:
    """Throughput: compress a bonded lattice between platens, contact
    detection live, and report particle-steps per second, peak memory and a
    digest of the final state (equal digests: bitwise equal runs)."""
    import json
    import resource

    from grainlink import _core

    for name, v, low in (("--discs", discs, 4), ("--steps", steps, 1), ("--threads", threads, 1)):
        if v < low:
            _fail(InputError(f"invalid {name}: got {v}, expected at least {low}"))
    try:
        report = json.loads(_core.bench_lattice(discs, steps, threads, instruction_set.value, bond_law.value))
    except (InputError, SimulationError) as e:
        _fail(e)
    report["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if json_out:
        typer.echo(json.dumps(report))
    else:
        typer.echo(f"{report['discs']} discs, {report['bonds']} bonds, {report['steps']} steps on {threads} thread(s): "
                   f"{report['wall_s']:.3f} s, {report['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s, "
                   f"peak RSS {report['peak_rss_bytes'] / 2**20:.0f} MiB, {report['instruction_set']}, {report['bond_law']}, digest {report['state_digest']}")


class Study(str, Enum):
    delenne2002 = "delenne2002"


@app.command()
def reproduce(
    study: Study = typer.Argument(..., help="The study to reproduce: delenne2002 (the paper's 33-disc samples)."),
    out: Path = typer.Option(..., "--out", help="Folder to write the cases, summary.json, curves.png and the report into."),
    platen_friction: float = typer.Option(_DEFAULT_FRICTION, "--platen-friction", help="Friction coefficient μ between grains and platens."),
    speed: float = typer.Option(0.01, "--speed", help="Velocity of the upper platen (m/s)."),
    contact_law: ContactLawName = typer.Option(_DEFAULT_CONTACT_LAW, "--contact-law", help="The contact law, by its type, with its default parameters (grainlink.laws)."),
    regularisation_velocity: Optional[float] = typer.Option(None, "--regularisation-velocity", "--friction-velocity", help="viscous_coulomb: the regularisation velocity v_reg (m/s) below which friction grows linearly with the sliding velocity (default: the law's; --friction-velocity is the same option)."),
    no_movies: bool = typer.Option(False, "--no-movies", help="Skip the movies (faster)."),
    no_checks: bool = typer.Option(False, "--no-checks", help="Skip the quasi-static checks (halved velocity and dt)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """Reproduce the paper's validation: the intact sample and the defects
    12, 13, 18, 19 compressed until ruin, with curves, fracture patterns,
    movies, quasi-static checks and a report."""
    from grainlink import reproduce as rep
    from grainlink.compression import CompressionSettings

    try:
        law = _contact_law(contact_law, regularisation_velocity)
        settings = CompressionSettings(speed=speed, platen_friction=platen_friction, contact_law=law)
        settings.check()
        folder = _out_folder(out, overwrite)
        bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=len(rep.CASES), desc="cases", unit="case", file=sys.stderr)
        seen: list[str] = []

        def progress(case: str, d: float, f: float, b: int) -> None:
            if bar is not None:
                if case not in seen:
                    if seen:
                        bar.update(1)
                    seen.append(case)
                bar.set_postfix(case=case, travel=f"{d * 1e3:.3f} mm", force=f"{f / 1e3:.1f} kN", broken=b, refresh=False)
                _redraw(bar)

        log = (lambda m: bar.write(m)) if bar is not None else typer.echo
        with folder.writing() as d:
            rep.run(d, settings, movies=not no_movies, checks=not no_checks, progress=progress, log=log)
        if bar is not None:
            bar.update(1)
            bar.close()
    except (InputError, SimulationError) as e:
        _fail(e)
    typer.echo(f"report: {out / 'report.html'}")


class MaterialTestName(str, Enum):
    ucs = "ucs"
    tension = "tension"
    brazilian = "brazilian"
    biaxial = "biaxial"


@app.command("test")
def material_test(
    kind: MaterialTestName = typer.Argument(..., help="ucs, tension, brazilian or biaxial."),
    sample: Path = typer.Option(..., "--sample", help="A TOML file with a \\[sample] table (the keys of a scenario's), or a folder holding grains.csv and bonds.csv."),
    out: Path = typer.Option(..., "--out", help="Folder to write curve.csv, summary.json, events.csv, curve.png and fracture.png into (one subfolder per confinement for biaxial)."),
    material: Optional[Path] = typer.Option(None, "--material", help="Material file (TOML), e.g. from grainlink calibrate. Default: the paper's."),
    platen_friction: float = typer.Option(0.0, "--platen-friction", help="Friction coefficient μ between grains and platens (default 0: lubricated ends)."),
    confining: Optional[list[float]] = typer.Option(None, "--confining", help="biaxial: a lateral stress (Pa, compression positive); repeat for several (default 1e6 and 2e6)."),
    strain_rate: Optional[float] = typer.Option(None, "--strain-rate", help="Axial strain rate (1/s); default from the sample's height and the bonds' wave speed."),
    check_rate: bool = typer.Option(False, "--check-rate", help="Run again at half the strain rate and report the change of the strength (summary.json rate_check)."),
    movie: bool = typer.Option(False, "--movie", help="Also write movie.mp4 of the test."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """A standard material test on a bonded sample: unconfined compression
    (ucs), direct tension, Brazilian (diametral compression of a disc) or
    biaxial (lateral stress held by servo-controlled walls; Mohr-Coulomb fit).
    Stresses use the cylinders' length L as the thickness. SI units."""
    from grainlink import material_tests as mt
    from grainlink.material_outputs import write_test

    try:
        import math

        for flag, v, low in (("--strain-rate", strain_rate, "> 0 (1/s)"), ("--platen-friction", platen_friction, "≥ 0"),
                             *(("--confining", c, "≥ 0 (Pa)") for c in confining or ())):
            if v is not None and not (math.isfinite(v) and (v > 0 if flag == "--strain-rate" else v >= 0)):
                raise InputError(f"invalid {flag}: got {v}, expected a finite value {low}")
        if kind is not MaterialTestName.biaxial and confining:
            raise InputError(f"invalid --confining: got {confining}, but only the biaxial test takes a lateral stress")
        mat = _material(material)
        smp, length = mt.load_sample(sample)
        settings = mt.TestSettings(strain_rate=strain_rate, platen_friction=platen_friction, movie=movie)
        settings.check()
        folder = _out_folder(out, overwrite, inputs=[sample, material])
        run = getattr(mt, kind.value)
        kw = {"confining": confining or mt.DEFAULT_CONFINING} if kind is MaterialTestName.biaxial else {}
        result = run(smp, mat, settings, length=length, check_rate=check_rate, **kw)
    except SimulationError as e:
        if getattr(e, "result", None) is not None:
            with folder.writing() as d:
                write_test(getattr(e, "result"), d, f"{kind.value}, diverged")
            typer.echo(f"grainlink: the curve up to the divergence is in {folder.shown} (summary.json status diverged)", err=True)
        _fail(e)
    except InputError as e:
        _fail(e)
    with folder.writing() as d:
        files = _shown(write_test(result, d, f"{kind.value}, {len(smp)} grains", movie=movie), d, folder)
    _report_test(kind.value, result, files)


def _report_test(kind: str, result: TestResult, files: dict[str, Any]) -> None:
    """What `grainlink test` (and `grainlink run` of a [test] scenario) prints."""
    s = result.summary
    if kind == "biaxial":
        for p in s["peaks"]:
            typer.echo(f"biaxial: σ3 {p['lateral_stress_Pa'] / 1e6:.4g} MPa, peak deviator {p['peak_deviator_Pa'] / 1e6:.4g} MPa")
        c, phi = s["cohesion_Pa"], s["friction_angle_deg"]
        typer.echo("Mohr-Coulomb: " + ("needs two confinements" if c is None else f"c = {c / 1e6:.4g} MPa, φ = {phi:.3g}°"))
    else:
        E = s["youngs_modulus_Pa"]
        typer.echo(f"{kind}: peak {s['peak_stress_Pa'] / 1e6:.4g} MPa at strain {s['strain_at_peak']:.4g}, "
                   f"E {'—' if E is None else f'{E / 1e9:.4g} GPa'}, {s['cracks']['total']} cracks, "
                   f"inertial number {s['inertial_number']:.2g}, {s['steps']} steps in {s['wall_time_s']:.2f} s")
        if "rate_check" in s:
            rc = s["rate_check"]
            typer.echo(f"  half rate: strength changes by {rc['relative_difference']:.2%} "
                       f"({'within' if rc['within_2_percent'] else 'NOT within'} 2%)")
    for name, p in files.items():
        typer.echo(f"  {name}: {p}")


def _run_test_scenario(sc: Scenario, out: Path, restart: Optional[Path], threads: Optional[int], overwrite: bool) -> None:
    """`grainlink run` of a scenario with a [test] table: what `grainlink
    test` writes, and manifest.json."""
    from grainlink.material_scenario import run_test_scenario

    if restart is not None:
        raise InputError("invalid --restart: a scenario with a [test] table runs whole, from its sample (no state.json)")
    try:
        result, files, _ = run_test_scenario(sc, out, overwrite=overwrite, threads=threads)
    except SimulationError as e:
        if getattr(e, "result", None) is not None:
            typer.echo(f"grainlink: the curve up to the divergence is in {out} (summary.json status diverged)", err=True)
        _fail(e)
    assert sc.model.test is not None  # only a [test] scenario comes here
    _report_test(sc.model.test.kind, result, files)


@app.command()
def sample(
    sample_file: Path = typer.Argument(..., help="SAMPLE.toml: a [sample] table (the keys of a scenario's, any generator) and optionally [scenario] seed."),
    out: Path = typer.Option(..., "--out", help="Folder to write grains.csv, bonds.csv, sample.json and sample.png into."),
    overwrite: bool = typer.Option(False, "--overwrite", help=_OVERWRITE_HELP),
) -> None:
    """Make a sample (e.g. generator = "compacted": a dense isotropic bonded
    packing, docs/material-tests.md) and write it with its report; the
    scenario generator "file" and every --sample option read the folder back."""
    from grainlink.genesis import sample_from_file
    from grainlink.sample_report import write_sample

    try:
        folder = _out_folder(out, overwrite, inputs=[sample_file])
        made = sample_from_file(sample_file)
    except (InputError, SimulationError) as e:
        _fail(e)
    with folder.writing() as d:
        files = _shown(write_sample(made, d, str(sample_file)), d, folder)
    r = made.report
    assert r is not None  # sample_from_file gives the sample its report
    a = r["fabric_anisotropy"]
    typer.echo(f"{sample_file}: {r['grains']} discs, {r['bonds']} bonds, porosity {r['porosity']:.4f}, "
               f"coordination {r['coordination_number']:.3f} (mechanical {r['mechanical_coordination_number']:.3f}), "
               f"anisotropy {'—' if a is None else f'{a:.4f}'}"
               + (f", stress {r['compaction']['mean_stress_Pa']:.5g} Pa in {r['compaction']['wall_time_s']:.1f} s" if "compaction" in r else ""))
    for name, p in files.items():
        typer.echo(f"  {name}: {p}")


def _print(text: str) -> None:
    """Prints to standard output; a reader that closes early (`grainlink
    check X | head`) is not an error: the rest is dropped, exit code 0."""
    try:
        typer.echo(text)
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        raise typer.Exit(code=0)


def _one_line_help() -> None:
    """Each command's help as its docstring with the line breaks of the
    source folded, so the terminal wraps it, never mid-sentence."""
    for info in app.registered_commands:
        if info.help is None and info.callback is not None and info.callback.__doc__:
            info.help = " ".join(info.callback.__doc__.split())


def main() -> None:
    _one_line_help()
    app()


if __name__ == "__main__":
    main()
