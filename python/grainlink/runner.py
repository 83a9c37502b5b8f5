"""Running a scenario and writing its outputs: series.csv, events.csv, VTK
snapshots, the restart file state.json, manifest.json and, at the end,
summary.json (the run in a few numbers, see Run.summary). Every file is
written atomically; a run killed at any moment leaves valid files of what it
had finished, and Ctrl-C stops cleanly after writing them.

state.json is written with series.csv (series first) every few flushes, so
a SIGKILL leaves a state to resume from; a run resumed in place
(``--restart DIR/state.json --out DIR``) keeps the rows of series.csv up to
the state's step, drops those after it, and goes on: its files are those of
the run uninterrupted, row for row. A state carries the grainlink version,
the digest of the physical part of its scenario (everything but the keys in
RESTART_FREE) and a digest of its own content; a restart checks the three."""

from __future__ import annotations

import copy
import hashlib
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, Callable, NoReturn

import numpy as np

import grainlink
from grainlink._core import InputError
from grainlink.analysis import fragments
from grainlink.inputs import read_text
from grainlink.loop import StopConditions, run_loop
from grainlink.io import _interrupts_deferred, atomic_write_text, finite_json, write_csv, write_json
from grainlink.outdir import OutputFolder
from grainlink.simulation import Simulation

if TYPE_CHECKING:
    from grainlink.results import Results
    from grainlink.scenario import Scenario

STATE_FORMAT = "grainlink-run-state-2"
EVENT_COLUMNS = ["time_s", "step", "bond_id", "grain_i", "grain_j", "x_m", "y_m", "normal_force_N",
                 "tangential_force_N", "moment_Nm", "term_1", "term_2", "term_3", "zeta", "energy_J"]

#: Scenario keys a restart may change: when to stop, what to write, threads
#: (bitwise the same for any number) and the name. Everything else (sample,
#: materials, laws, platens, driven grains, loading, time step, damping) is
#: the physics the state belongs to.
RESTART_FREE = (("stop",), ("output",), ("time", "threads"), ("scenario", "name"))

#: state.json is rewritten every STATE_FLUSHES × output.flush_seconds of
#: wall time, and never more often than STATE_COST_FACTOR times as long as
#: writing it takes (large samples: at most a tenth of the run in writes).
STATE_FLUSHES = 5
STATE_COST_FACTOR = 10.0


def physical_scenario(scenario: Scenario) -> dict[str, Any]:
    """The resolved scenario without the keys a restart may change."""
    d: dict[str, Any] = copy.deepcopy(scenario.resolved())
    for path in RESTART_FREE:
        node = d
        for k in path[:-1]:
            node = node.get(k, {})
        node.pop(path[-1], None)
    return d


def _canonical(obj: Any) -> str:
    """Canonical JSON: sorted keys, no spaces, floats as repr, ASCII; no NaN."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha256(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj).encode("utf-8")).hexdigest()


def scenario_digest(scenario: Scenario) -> str:
    """sha256 of the canonical JSON of :func:`physical_scenario`."""
    return _sha256(finite_json(physical_scenario(scenario)))


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    if isinstance(d, list) and d and all(isinstance(x, dict) for x in d):
        out = {}
        for i, v in enumerate(d):
            out.update(_flat(v, f"{prefix}{i}."))
        return out
    return {prefix[:-1]: d}


def _differences(saved: dict[str, Any], now: dict[str, Any], limit: int = 5) -> str:
    a, b = _flat(saved), _flat(now)
    keys = sorted((k for k in set(a) | set(b) if a.get(k, "unset") != b.get(k, "unset")), key=lambda k: (not k.startswith("sample."), k))
    parts = [f"{k}: the state's {json.dumps(a.get(k, 'unset'))}, the scenario's {json.dumps(b.get(k, 'unset'))}" for k in keys[:limit]]
    more = f"; and {len(keys) - limit} more" if len(keys) > limit else ""
    return "; ".join(parts) + more


def _no_constant(name: str) -> NoReturn:
    raise ValueError(f"{name} is not JSON")


def read_state(path: Path, scenario: Scenario) -> dict[str, Any]:
    """The run state in ``path``, checked against ``scenario`` (InputError
    saying what is wrong or what differs)."""
    def refuse(why: str) -> NoReturn:
        raise InputError(f"invalid --restart: {path} {why}")

    text = read_text(path, "--restart")
    try:
        state = json.loads(text, parse_constant=_no_constant)
    except ValueError as e:
        refuse(f"is not JSON ({e}), expected a grainlink run state")
    if isinstance(state, dict) and state.get("format") == "grainlink-run-state-1":
        refuse("was written by an older grainlink (format grainlink-run-state-1), without the digests "
               f"a restart checks (format {STATE_FORMAT}): run the scenario again")
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        got = state.get("format") if isinstance(state, dict) else type(state).__name__
        refuse(f"is not a grainlink run state of format {STATE_FORMAT} (format {json.dumps(got)})")
    kinds = {"grainlink_version": str, "scenario_digest": str, "scenario": dict, "runner": dict, "engine": dict, "digest": str}
    missing = [k for k in kinds if k not in state]
    if missing:
        refuse(f"lacks the keys {', '.join(missing)}")
    wrong = [k for k, t in kinds.items() if not isinstance(state[k], t)]
    if wrong:
        refuse(f"has keys of the wrong type: {', '.join(wrong)}")
    body = {k: v for k, v in state.items() if k != "digest"}
    if _sha256(body) != state["digest"]:
        refuse("was changed after grainlink wrote it: its content does not match its digest (edited or damaged)")
    if state["grainlink_version"] != grainlink.__version__:
        refuse(f"was written by grainlink {state['grainlink_version']}, this is {grainlink.__version__}: "
               f"a restart goes on bitwise only under the version that wrote it")
    if state["scenario_digest"] != scenario_digest(scenario):
        try:
            grains = f" (the state has {len(state['engine']['grains']['id'])} grains, the scenario {len(scenario.sample)})"
        except (KeyError, TypeError):
            grains = ""
        refuse(f"belongs to another scenario than {scenario.source or 'this one'}{grains}: "
               f"{_differences(state['scenario'], physical_scenario(scenario))}; a restart may change only "
               f"stop.*, output.*, time.threads and scenario.name")
    peak = state["runner"].get("peak_force")
    if not isinstance(peak, (int, float)) or isinstance(peak, bool):
        refuse("lacks runner.peak_force (a number)")
    checked: dict[str, Any] = state
    return checked


def _restore(state: dict[str, Any], path: Path, scenario: Scenario, threads: int) -> Simulation:
    try:
        sim = Simulation.from_state(json.dumps(state["engine"]), threads, sample=scenario.sample)
    except InputError as e:
        raise InputError(f"invalid --restart: {path}: {e}") from None
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"invalid --restart: {path} holds an engine state grainlink cannot read ({e!r})") from None
    sim.platens = scenario.platen_list
    return sim


def _history(folder: Path, step: int, header: list[str], digest: str) -> list[str]:
    """The lines of ``folder``/series.csv up to ``step``, if that folder
    holds a run of the same scenario (its manifest says so); else none."""
    try:
        m = json.loads((folder / "manifest.json").read_text())
        if m.get("scenario_digest") != digest:
            return []
        lines = (folder / "series.csv").read_text().splitlines()
    except (OSError, ValueError, AttributeError):
        return []
    if not lines or lines[0] != ",".join(header):
        return []
    kept, last = [], -1
    for line in lines[1:]:
        f = line.split(",")
        try:
            s = int(f[1])
        except (IndexError, ValueError):
            break
        if len(f) != len(header) or s > step or s <= last:
            break
        kept.append(line)
        last = s
    return kept


def _same_folder(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


class _Interrupts:
    """Ctrl-C during the run loop sets a flag the loop reads once a round,
    after the round's records: an interrupted run stops on a recorded step,
    and a run resumed from its state writes what the run uninterrupted would
    have. Only where Ctrl-C raises KeyboardInterrupt (main thread, default
    handler); elsewhere SIGINT is left as it is."""

    def __init__(self) -> None:
        self.caught = False
        self.previous: Callable[[int, FrameType | None], Any] | int | None = None

    def __enter__(self) -> _Interrupts:
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self.previous = signal.signal(signal.SIGINT, self._catch)
        return self

    def _catch(self, signum: int, frame: FrameType | None) -> None:
        self.caught = True

    def __exit__(self, *exc: object) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        return None


def series_columns(n_platens: int) -> list[str]:
    cols = ["time_s", "step"]
    for k in range(n_platens):
        cols += [f"platen{k}_displacement_m", f"platen{k}_force_N"]
    return cols + ["broken_bonds", "kinetic_J", "elastic_J", "dissipated_J", "energy_balance_error_J"]


class Run:
    """The state of a run around the engine: its series, its stop
    conditions, its files."""

    def __init__(self, scenario: Scenario, out: Path, sim: Simulation, runner_state: dict[str, Any] | None, threads: int, restart: Path | None):
        self.scenario = scenario
        self.model = scenario.model
        self.out = out
        self.sim = sim
        self.threads = threads
        self.restart = restart
        # What the state carries of the scenario, and its digest: computed once.
        self.physical = finite_json(physical_scenario(scenario))
        self.digest = _sha256(self.physical)
        r = runner_state or {}
        # Checked by the scenario: a platen index in range, or no platen and no stop condition that needs one.
        self.watched = scenario.watched_platen
        st = self.model.stop
        self.stops = StopConditions(max_steps=st.max_steps, duration=st.duration, broken_bonds=st.broken_bonds,
                                    platen=self.watched, platen_travel=st.platen_travel, force_drop=st.force_drop,
                                    every=self.model.output.every, peak_force=r.get("peak_force", 0.0))
        self.header = series_columns(len(sim.platens))
        self.prefix: list[str] = []  # series.csv lines kept from before a restart, as written
        self.last_row: list[Any] | None = None
        self.rows: list[list[Any]] = []
        self.snapshots: list[tuple[float, str, str]] = []
        self.started = time.perf_counter()
        self.last_flush = self.started
        self.last_state = self.started
        self.state_cost = 0.0
        self.status = "running"
        self.stopped_by: str | None = None
        self.error: str | None = None
        row = {int(g): k for k, g in enumerate(sim.ids)}
        self.bond_rows = np.array([(row[int(a)], row[int(b)]) for a, b in sim.bond_grains], dtype=np.int64).reshape(-1, 2)

    def keep_history(self, lines: list[str]) -> None:
        """Starts series.csv with these lines (a restart's history)."""
        self.prefix = lines
        if lines:
            self.last_row = [float(x) for x in lines[-1].split(",")]

    def keep_snapshots(self, folder: Path, step: int) -> None:
        """A restart in place: the snapshots up to ``step`` stay listed, the
        files of later ones (written before a kill) are removed."""
        import xml.etree.ElementTree as ET

        from grainlink.results import read_snapshots

        try:
            snaps = read_snapshots(folder)
        except (OSError, ET.ParseError, TypeError, ValueError):  # an unreadable .pvd: the list starts afresh
            snaps = []
        def tag(f: str) -> int | None:
            try:
                return int(Path(f).stem.rsplit("_", 1)[-1])
            except (TypeError, ValueError):
                return None

        self.snapshots = [s for s in snaps if (t := tag(s[1])) is not None and t <= step]
        for f in (folder / "vtk").glob("*_*.vtu") if (folder / "vtk").is_dir() else ():
            if (t := tag(f.name)) is not None and t > step:
                f.unlink()
        if len(self.snapshots) != len(snaps):
            from grainlink import vtk

            vtk.write_collection(self.out / "grains.pvd", [(t, f) for t, f, _ in self.snapshots])
            vtk.write_collection(self.out / "bonds.pvd", [(t, f) for t, _, f in self.snapshots])

    # -- records -------------------------------------------------------------
    def record(self) -> None:
        sim = self.sim
        e = sim.energy()
        row = [sim.time, sim.step]
        disp, force = sim.platen_displacements, sim.platen_normal_forces
        for k, p in enumerate(sim.platens):
            n = np.asarray(p.normal, dtype=float)
            row += [float(disp[k] @ (n / np.linalg.norm(n))), float(force[k])]
        dissipated = e.friction + e.damping + e.bond_damage + e.rupture
        row += [sim.broken_bonds, e.kinetic, e.elastic_bonds + e.elastic_contacts, dissipated, e.balance_error]
        self.rows.append(row)
        self.last_row = row

    @property
    def peak_force(self) -> float:
        """The watched platen's largest compressive force at the records so far (N)."""
        return self.stops.peak_force

    def snapshot(self) -> None:
        if not self.model.output.vtk:
            return
        from grainlink import vtk

        sim = self.sim
        tag = f"{sim.step:010d}"
        d = self.out / "vtk"
        labels = fragments(len(sim.ids), self.bond_rows, sim.bond_intact)
        g = vtk.write_grains(d / f"grains_{tag}.vtu", sim.positions, sim.radii, sim.velocities, sim.angles, sim.ids, labels)
        b = vtk.write_bonds(d / f"bonds_{tag}.vtu", sim.positions, self.bond_rows, sim.bond_intact, sim.bond_zeta,
                            sim.bond_ids, sim.bond_damage)
        self.snapshots.append((sim.time, f"vtk/{g.name}", f"vtk/{b.name}"))
        vtk.write_collection(self.out / "grains.pvd", [(t, f) for t, f, _ in self.snapshots])
        vtk.write_collection(self.out / "bonds.pvd", [(t, f) for t, _, f in self.snapshots])

    def flush(self, state: bool | None = None) -> None:
        """series.csv and events.csv, then (periodically, or when ``state``)
        state.json, then the manifest: a state is never ahead of the series."""
        write_csv(self.out / "series.csv", self.header, self.rows, prefix=self.prefix)
        if self.model.output.events:
            write_csv(self.out / "events.csv", EVENT_COLUMNS,
                      ([e.time, e.step, e.bond_id, e.grain_i, e.grain_j, e.position[0], e.position[1], e.normal_force,
                        e.tangential_force, e.moment, *e.terms, e.zeta, e.energy] for e in self.sim.events))
        now = time.perf_counter()
        if state is None:
            state = now - self.last_state > max(STATE_FLUSHES * self.model.output.flush_seconds, STATE_COST_FACTOR * self.state_cost)
        if state and self.model.output.state:
            t0 = time.perf_counter()
            self.write_state()
            self.state_cost = time.perf_counter() - t0
            self.last_state = time.perf_counter()
        self.write_manifest()
        self.last_flush = time.perf_counter()

    def state_text(self) -> str:
        """state.json: canonical JSON, its ``digest`` the sha256 of the
        canonical JSON of every other key (the engine's part is parsed once:
        the engine writes non-finite floats as null)."""
        body = finite_json({"format": STATE_FORMAT, "grainlink_version": grainlink.__version__,
                            "scenario_digest": self.digest, "scenario": self.physical,
                            "runner": {"peak_force": self.peak_force}})
        body["engine"] = json.loads(self.sim.save_state())
        text = _canonical(body)
        # "digest" sorts before every other key: this is the canonical JSON of the whole.
        return '{"digest":"%s",%s' % (hashlib.sha256(text.encode("utf-8")).hexdigest(), text[1:])

    def write_state(self) -> Path:
        return atomic_write_text(self.out / "state.json", self.state_text() + "\n")

    def summary(self) -> dict[str, Any]:
        """summary.json: the run in a few numbers, from every row of
        series.csv (a restart's kept rows included). Per platen: the peak of
        its compressive force (N), the travel at that peak (m, along its
        inward normal) and the initial stiffness (N/m, the slope between 10%
        and 50% of the peak, compression.initial_stiffness; null for a platen
        that does not move or a curve of too few rows)."""
        from grainlink.compression import initial_stiffness

        rows = [[float(x) for x in line.split(",")] for line in self.prefix] + [list(map(float, r)) for r in self.rows]
        table = np.array(rows, dtype=float).reshape(len(rows), len(self.header))
        platens = []
        for k in range(len(self.sim.platens)):
            d, f = table[:, 2 + 2 * k], table[:, 3 + 2 * k]
            ip = int(np.argmax(f)) if len(f) else 0
            moved = len(d) > 0 and np.ptp(d) > 0
            platens.append({"peak_force_N": float(f[ip]) if len(f) else None,
                            "travel_at_peak_m": float(d[ip]) if len(d) else None,
                            "stiffness_N_per_m": initial_stiffness(d, f) if moved else None})
        last = self.last_row
        return {"status": self.status, "stopped_by": self.stopped_by, "watched_platen": self.watched, "platens": platens,
                "broken_bonds": int(self.sim.broken_bonds), "bonds": len(self.bond_rows),
                "energy_balance_error_J": None if last is None else float(last[-1]),
                "steps": int(self.sim.step), "simulated_time_s": float(self.sim.time),
                "wall_time_s": time.perf_counter() - self.started}

    def write_summary(self) -> None:
        write_json(self.out / "summary.json", self.summary())

    def write_manifest(self) -> None:
        write_json(self.out / "manifest.json", {
            "grainlink_version": grainlink.__version__,
            "status": self.status,
            "stopped_by": self.stopped_by,
            "error": self.error,
            "scenario_file": self.scenario.source,
            "scenario": self.scenario.resolved(),
            "scenario_digest": self.digest,
            "seed": self.model.scenario.seed,
            "threads": self.threads,
            "steps": self.sim.step,
            "simulated_time_s": self.sim.time,
            "dt_s": self.sim.dt,
            "wall_time_s": time.perf_counter() - self.started,
            "restarted_from": None if self.restart is None else str(self.restart),
            "snapshots": len(self.snapshots),
        })

    def estimated_total(self) -> int:
        st, sim = self.model.stop, self.sim
        total: int = st.max_steps
        if st.duration is not None:
            total = min(total, int(st.duration / sim.dt) + 1)
        if st.platen_travel is not None and self.watched is not None:
            v = float(np.linalg.norm(self.sim.platens[self.watched].velocity))
            if v > 0:
                total = min(total, int(st.platen_travel / (v * sim.dt)) + 1)
        return total


def run_scenario(scenario: Scenario, out: Path, restart: Path | None = None, progress: bool = False, threads: int | None = None,
                 overwrite: bool = False) -> Results:
    """Runs ``scenario`` into the folder ``out`` (see docs/scenario.md, the
    output folder and restart rules). Bad input raises InputError before
    anything is written; a divergence (SimulationError) is raised after the
    outputs so far are written with status ``diverged``; Ctrl-C raises
    KeyboardInterrupt after the outputs are written (status ``interrupted``)."""
    from grainlink.results import Results

    out = Path(out)
    threads = threads or scenario.model.time.threads
    state = None
    if restart is not None:
        restart = Path(restart)
        state = read_state(restart, scenario)
    in_place = restart is not None and out.is_dir() and _same_folder(restart.parent, out)
    try:
        folder = OutputFolder(out, overwrite=overwrite, own=in_place, inputs=[scenario.source, restart]).check()
    except InputError as e:
        if restart is None and (out / "state.json").is_file() and "already holds files" in str(e):
            raise InputError(f"{e}; or go on with the run it holds: --restart {out / 'state.json'}") from None
        raise
    sim = _restore(state, restart, scenario, threads) if state is not None and restart is not None else scenario.simulation(threads)
    run = Run(scenario, out, sim, None if state is None else state["runner"], threads, restart)
    if state is not None and restart is not None:
        run.keep_history(_history(restart.parent, sim.step, run.header, run.digest))
    run.out = folder.open()
    try:
        if in_place and not overwrite:
            run.keep_snapshots(out, sim.step)
        return _loop(run, folder, restart, progress, Results)
    except BaseException:
        if run.status == "running":
            folder.discard()
        raise


def _loop(run: Run, folder: OutputFolder, restart: Path | None, progress: bool, Results: type[Results]) -> Results:
    sim = run.sim
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=run.estimated_total(), initial=sim.step, unit="step", file=sys.stderr, dynamic_ncols=True,
                   mininterval=0.1)
    if run.last_row is None or int(run.last_row[1]) != sim.step:
        run.record()
        run.stops.observe(sim)
    if run.model.output.snapshots and restart is None:
        run.snapshot()
    run.flush(state=False)
    snaps = run.model.output.snapshots

    def after_chunk(sim: Simulation) -> None:
        run.record()
        if snaps and sim.step % snaps == 0:
            run.snapshot()
        if bar is not None:
            bar.update(sim.step - bar.n)
            f = sim.platen_normal_forces
            bar.set_postfix_str(f"t={sim.time:.4g} s, force={f[run.watched] if run.watched is not None else 0:.4g} N, broken={sim.broken_bonds}",
                                refresh=False)
        if time.perf_counter() - run.last_flush > run.model.output.flush_seconds:
            run.flush()

    try:
        with _Interrupts() as interrupts:
            reason = run_loop(sim, run.stops, after_chunk, marks=(snaps,), halt=lambda: interrupts.caught,
                              check_first=restart is not None)
        run.status, run.stopped_by = ("finished", reason) if reason else ("interrupted", "interrupt")
    except KeyboardInterrupt:
        run.status = "interrupted"
        run.stopped_by = "interrupt"
    except grainlink.SimulationError as e:
        run.status = "diverged"
        run.stopped_by = "divergence"
        run.error = str(e)
        with _interrupts_deferred():
            run.flush(state=False)
            run.write_summary()
            folder.commit()
        raise
    finally:
        if bar is not None:
            bar.close()
    with _interrupts_deferred():  # a Ctrl-C now waits for the record to be whole and swapped in
        if not run.snapshots or run.snapshots[-1][0] != sim.time:
            run.snapshot()
        run.flush(state=True)
        run.write_summary()
        folder.commit()
    if run.status == "interrupted":
        raise KeyboardInterrupt
    return Results(folder.shown)
