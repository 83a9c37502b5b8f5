"""Running a scenario and writing its outputs: series.csv, events.csv, VTK
snapshots, the restart file state.json and manifest.json. Every file is
written atomically; a run killed at any moment leaves valid files of what it
had finished, and Ctrl-C stops cleanly after writing them."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import grainlink
from grainlink._core import InputError
from grainlink.analysis import fragments
from grainlink.io import write_csv, write_json
from grainlink.simulation import Simulation

STATE_FORMAT = "grainlink-run-state-1"
EVENT_COLUMNS = ["time_s", "step", "bond_id", "grain_i", "grain_j", "x_m", "y_m", "normal_force_N",
                 "tangential_force_N", "moment_Nm", "term_1", "term_2", "term_3", "zeta", "energy_J"]


def series_columns(n_platens: int) -> list[str]:
    cols = ["time_s", "step"]
    for k in range(n_platens):
        cols += [f"platen{k}_displacement_m", f"platen{k}_force_N"]
    return cols + ["broken_bonds", "kinetic_J", "elastic_J", "dissipated_J", "energy_balance_error_J"]


class Run:
    """The state of a run around the engine: its series, its stop
    conditions, its files."""

    def __init__(self, scenario, out: Path, sim: Simulation, runner_state: dict | None, threads: int, restart: Path | None):
        self.scenario = scenario
        self.model = scenario.model
        self.out = out
        self.sim = sim
        self.threads = threads
        self.restart = restart
        r = runner_state or {}
        self.peak_force = r.get("peak_force", 0.0)
        # Checked by the scenario: a platen index in range, or no platen and no stop condition that needs one.
        self.watched = scenario.watched_platen
        self.rows: list[list] = []
        self.snapshots: list[tuple[float, str, str]] = []
        self.started = time.perf_counter()
        self.last_flush = self.started
        self.status = "running"
        self.stopped_by = None
        row = {int(g): k for k, g in enumerate(sim.ids)}
        self.bond_rows = np.array([(row[int(a)], row[int(b)]) for a, b in sim.bond_grains], dtype=np.int64).reshape(-1, 2)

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
        if self.watched is not None:
            self.peak_force = max(self.peak_force, float(force[self.watched]))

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

    def flush(self, final: bool = False) -> None:
        write_csv(self.out / "series.csv", series_columns(len(self.sim.platens)), self.rows)
        if self.model.output.events:
            write_csv(self.out / "events.csv", EVENT_COLUMNS,
                      ([e.time, e.step, e.bond_id, e.grain_i, e.grain_j, e.position[0], e.position[1], e.normal_force,
                        e.tangential_force, e.moment, *e.terms, e.zeta, e.energy] for e in self.sim.events))
        self.write_manifest()
        self.last_flush = time.perf_counter()

    def write_state(self) -> Path:
        state = {"format": STATE_FORMAT, "runner": {"peak_force": self.peak_force},
                 "engine": json.loads(self.sim.save_state())}
        return write_json(self.out / "state.json", state)

    def write_manifest(self) -> None:
        write_json(self.out / "manifest.json", {
            "grainlink_version": grainlink.__version__,
            "status": self.status,
            "stopped_by": self.stopped_by,
            "scenario_file": self.scenario.source,
            "scenario": self.scenario.resolved(),
            "seed": self.model.scenario.seed,
            "threads": self.threads,
            "steps": self.sim.step,
            "simulated_time_s": self.sim.time,
            "dt_s": self.sim.dt,
            "wall_time_s": time.perf_counter() - self.started,
            "restarted_from": None if self.restart is None else str(self.restart),
            "snapshots": len(self.snapshots),
        })

    # -- stop conditions ---------------------------------------------------------
    def should_stop(self) -> str | None:
        st, sim = self.model.stop, self.sim
        if sim.step >= st.max_steps:
            return "max_steps"
        if st.duration is not None and sim.time >= st.duration * (1 - 1e-12):
            return "duration"
        if st.broken_bonds is not None and sim.broken_bonds >= st.broken_bonds:
            return "broken_bonds"
        if self.watched is not None:
            if st.platen_travel is not None and abs(self.rows[-1][2 + 2 * self.watched]) >= st.platen_travel:
                return "platen_travel"
            if st.force_drop is not None and sim.broken_bonds > 0 and sim.platen_normal_forces[self.watched] < st.force_drop * self.peak_force:
                return "force_drop"
        return None

    def chunk(self) -> int:
        """Steps to the next record, never past max_steps or the duration."""
        st, sim = self.model.stop, self.sim
        n = self.model.output.every - sim.step % self.model.output.every
        n = min(n, st.max_steps - sim.step)
        if st.duration is not None:
            n = min(n, max(1, int(np.ceil((st.duration - sim.time) / sim.dt - 1e-9))))
        snaps = self.model.output.snapshots
        if snaps:
            n = min(n, snaps - sim.step % snaps)
        return max(1, n)

    def estimated_total(self) -> int:
        st, sim = self.model.stop, self.sim
        total = st.max_steps
        if st.duration is not None:
            total = min(total, int(st.duration / sim.dt) + 1)
        if st.platen_travel is not None and self.watched is not None:
            v = float(np.linalg.norm(self.sim.platens[self.watched].velocity))
            if v > 0:
                total = min(total, int(st.platen_travel / (v * sim.dt)) + 1)
        return total


def run_scenario(scenario, out: Path, restart: Path | None = None, progress: bool = False, threads: int | None = None):
    from grainlink.results import Results

    threads = threads or scenario.model.time.threads
    runner_state = None
    if restart is not None:
        if not restart.is_file():
            raise InputError(f"invalid --restart: file {restart} does not exist")
        try:
            state = json.loads(restart.read_text())
        except json.JSONDecodeError as e:
            raise InputError(f"invalid --restart: {restart} is not a grainlink state ({e})") from None
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            raise InputError(f"invalid --restart: {restart} is not a grainlink run state (format {STATE_FORMAT})")
        sim = Simulation.from_state(json.dumps(state["engine"]), threads, sample=scenario.sample)
        sim.platens = scenario.platen_list
        runner_state = state["runner"]
    else:
        sim = scenario.simulation(threads)
    out.mkdir(parents=True, exist_ok=True)
    run = Run(scenario, out, sim, runner_state, threads, restart)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=run.estimated_total(), initial=sim.step, unit="step", file=sys.stderr, dynamic_ncols=True)
    run.record()
    if run.model.output.snapshots and restart is None:
        run.snapshot()
    run.write_manifest()
    try:
        while True:
            before = sim.step
            sim.run(run.chunk())
            run.record()
            snaps = run.model.output.snapshots
            if snaps and sim.step % snaps == 0:
                run.snapshot()
            if bar is not None:
                bar.update(sim.step - before)
                f = sim.platen_normal_forces
                bar.set_postfix_str(f"t={sim.time:.4g} s, force={f[run.watched] if run.watched is not None else 0:.4g} N, broken={sim.broken_bonds}")
            if time.perf_counter() - run.last_flush > run.model.output.flush_seconds:
                run.flush()
            reason = run.should_stop()
            if reason:
                run.stopped_by = reason
                run.status = "finished"
                break
    except KeyboardInterrupt:
        run.status = "interrupted"
        run.stopped_by = "interrupt"
    except grainlink.SimulationError:
        run.status = "failed"
        run.stopped_by = "non-finite state"
        run.flush()
        raise
    finally:
        if bar is not None:
            bar.close()
    if not run.snapshots or run.snapshots[-1][0] != sim.time:
        run.snapshot()
    if run.model.output.state:
        run.write_state()
    run.flush(final=True)
    if run.status == "interrupted":
        raise KeyboardInterrupt
    return Results(out)
