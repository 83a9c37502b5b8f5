"""What runs on a campaign's workers: one run into ``runs/<run_id>/``
(written beside, renamed once whole), and the plugin that leaves Ctrl-C to
the campaign. Dask is imported here, not by a --dry-run."""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from pathlib import Path
from typing import Any

import grainlink
from grainlink._core import SimulationError
from grainlink.campaign_table import PART, finished_folder, row_from_folder

from distributed.diagnostics.plugin import WorkerPlugin  # noqa: E402 (a third-party import kept apart)


def _worker_name() -> str | None:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return None


def execute_run(task: dict[str, Any]) -> dict[str, Any]:
    """Runs one scenario (or its material test, a [test] scenario) on a
    worker into ``runs/<run_id>/`` (written beside, renamed once whole) and returns its result columns. A folder already
    whole is read, not run again (a task Dask reruns because the worker that
    had its result died), unless ``task['rerun']``."""
    from grainlink.scenario import Scenario
    from grainlink.runner import run_scenario

    runs = Path(task["runs"])
    final = runs / task["run_id"]
    worker = _worker_name()
    done = finished_folder(final)
    if done is not None and not task["rerun"]:
        m = json.loads((final / "manifest.json").read_text())
        return row_from_folder(final, done, m.get("error"), m.get("wall_time_s"), worker)
    part = runs / f".{task['run_id']}{PART}{os.getpid()}-{uuid.uuid4().hex[:8]}"
    t0 = time.perf_counter()
    try:
        sc = Scenario.from_dict(task["raw"], task["base"], task["source"])
        status, error = "ok", None
        try:
            if sc.model.test is not None:  # a material test: what grainlink test writes, and manifest.json
                from grainlink.material_scenario import run_test_scenario

                run_test_scenario(sc, part, threads=task["threads"])
            else:
                run_scenario(sc, part, threads=task["threads"])
        except SimulationError as e:
            status, error = "diverged", str(e)
        wall = time.perf_counter() - t0
        if finished_folder(part) is None:  # its folder removed meanwhile (a campaign started again cleaned it)
            raise RuntimeError(f"the run's folder {part} lost files while it ran")
        if not task["rerun"] and finished_folder(final) is not None:
            shutil.rmtree(part, ignore_errors=True)  # another attempt finished first: its folder stays
        else:
            _swap_in(part, final)
        return row_from_folder(final, status, error, wall, worker)
    except Exception as e:  # a run that raises is recorded, the campaign goes on
        shutil.rmtree(part, ignore_errors=True)
        return {"status": "failed", "error": f"{type(e).__name__}: {e}", "wall_s": time.perf_counter() - t0,
                "worker": worker, "grainlink_version": grainlink.__version__}


def _swap_in(part: Path, final: Path) -> None:
    """``part`` renamed to ``final``; an older ``final`` (a run retried) is
    moved aside first and removed after."""
    if not final.exists():
        os.rename(part, final)
        return
    old = final.parent / f".{final.name}.old-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    os.rename(final, old)
    os.rename(part, final)
    shutil.rmtree(old, ignore_errors=True)


class IgnoreSigint(WorkerPlugin):
    """A worker plugin: Ctrl-C on the terminal reaches the worker processes
    of our LocalCluster too; they leave it to the campaign, which cancels
    the runs and closes the cluster."""

    idempotent = True
    name = "grainlink-ignore-sigint"

    def setup(self, worker: Any) -> None:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
