"""Campaigns: many runs of a scenario on Dask (docs/campaigns.md).

``Campaign.load(path)`` reads and checks a campaign file
(:mod:`grainlink.campaign_spec`); ``run(out, client=…)`` runs what ``out``
lacks on a dask.distributed cluster (a LocalCluster of worker processes by
default, any scheduler by address or by a client) and writes into ``out``:

- ``runs/<run_id>/``: each run's outputs, what ``grainlink run`` writes,
  written into a hidden ``runs/.<run_id>.part-…`` folder and renamed once
  whole;
- ``runs.parquet`` and ``runs.csv`` (:mod:`grainlink.campaign_table`): one
  row per run done, rewritten atomically as runs finish;
- ``campaign.json``: the resolved spec, the design and every run planned;
- ``campaign.png``: the metrics against the varied keys
  (:mod:`grainlink.campaign_report`);
- ``.campaign.lock`` while it runs: a second campaign on ``out`` is
  refused (:mod:`grainlink.outlock`).

A run already done (its row ok, or its folder whole) is not run again;
``retry_failed`` reruns the failed and diverged ones. A run that raises is
recorded ``failed`` with its message; a worker killed mid-run loses nothing
already renamed into ``runs/``, and Dask reruns the interrupted run on
another or a restarted worker."""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import grainlink
from grainlink._core import InputError
from grainlink.campaign_spec import CampaignSpec, PlannedRun
from grainlink.campaign_table import PART, finished_folder, read_results, row_from_folder, table_columns, write_table
from grainlink.io import write_json

if TYPE_CHECKING:
    from distributed import Client, Future

    from grainlink.fit_runs import FitCampaign

CAMPAIGN_FORMAT = "grainlink-campaign-1"
#: runs.parquet and runs.csv are rewritten at most this often (s) while runs
#: finish (each rewrite is two files written and synced, about 30 ms), and
#: at the end; a run finished meanwhile is whole in runs/ and read back by
#: the next campaign if this one is killed before.
TABLE_SECONDS = 1.0
#: How long a campaign (or a fit) tries to reach a scheduler given by address.
CONNECT_TIMEOUT = "20s"
#: How often the campaign looks for runs finished (s); the workers do not wait on it.
POLL_SECONDS = 0.02


def cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _dashboard_available() -> bool:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


class Cluster:
    """The Dask client of a campaign: the caller's, one connected to a
    scheduler's address, or a LocalCluster of ``workers`` processes of one
    thread each (closed with the campaign)."""

    def __init__(self, client: Client | None = None, scheduler: str | None = None, workers: int | None = None,
                 log: Callable[[str], None] = print) -> None:
        from distributed import Client, LocalCluster

        self.own = None
        if client is not None:
            self.client = client
        elif scheduler is not None:
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as e:
                raise InputError(f"invalid --scheduler: cannot reach a Dask scheduler at {scheduler} ({e})") from None
        else:
            import logging

            dash = ":0" if _dashboard_available() else None
            self.own = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=dash,
                                    silence_logs=logging.ERROR)
            self.client = Client(self.own)
            from grainlink.campaign_worker import IgnoreSigint

            self.client.register_plugin(IgnoreSigint())
        if self.own is not None and not _dashboard_available():
            log("dashboard: off (install bokeh for Dask's dashboard)")
        elif "dashboard" in self.client.scheduler_info().get("services", {}):
            log(f"dashboard: {self.client.dashboard_link}")
        else:
            log("dashboard: off (the scheduler serves none)")

    def threads(self) -> int:
        return sum(self.client.nthreads().values())

    def close(self) -> None:
        if self.own is not None:
            self.client.close()
            self.own.close()


class Campaign:
    """A campaign file checked and planned. ``runs``: the runs it describes
    (:class:`grainlink.campaign_spec.PlannedRun`); ``keys``: the varied keys."""

    def __init__(self, spec: CampaignSpec) -> None:
        self.spec = spec

    @classmethod
    def load(cls, path: str | Path) -> "Campaign":
        """Reads and checks ``path``: InputError naming the key (and the
        design's first offending point) before anything runs."""
        return cls(CampaignSpec.load(path))

    @property
    def runs(self) -> list[PlannedRun]:
        return self.spec.runs

    @property
    def keys(self) -> list[str]:
        return self.spec.keys

    def table(self) -> list[dict[str, Any]]:
        """The runs planned: run_id, the varied keys' values, seed."""
        return [{"run_id": r.run_id, **r.values, "seed": r.seed} for r in self.runs]

    def run(self, out: str | Path, client: Client | None = None, *, scheduler: str | None = None, workers: int | None = None,
            threads_per_run: int = 1, retry_failed: bool = False, progress: bool = False, plot: bool = True,
            log: Callable[[str], None] = print) -> "CampaignState":
        """Runs into ``out`` what it lacks (see the module's docstring) and
        returns the state of the campaign. ``client``: a
        ``distributed.Client`` to run on; else ``scheduler`` (an address);
        else a LocalCluster of ``workers`` processes (default: the cores
        over ``threads_per_run``). Ctrl-C cancels the runs left, writes the
        table and raises KeyboardInterrupt. The state returned has ``rows``
        (run_id → the run's result columns: status, error, its summary, …),
        ``todo`` (the runs this call ran) and ``counts()`` (runs by status)."""
        from grainlink.outlock import FolderLock

        state = CampaignState(Path(out), self)
        state.prepare(retry_failed)  # the folder checked before the lock is made: a refusal writes nothing
        if threads_per_run < 1:
            raise InputError(f"invalid --threads-per-run: got {threads_per_run}, expected a count ≥ 1")
        if workers is not None and workers < 1:
            raise InputError(f"invalid --workers: got {workers}, expected a count ≥ 1")
        lock = FolderLock(out).acquire()  # another campaign running in `out`: refused (outlock.py)
        try:
            if lock.stale is not None:
                log(f"a stale lock of a campaign that ended without releasing it (process {lock.stale.get('pid')} on "
                    f"{lock.stale.get('host')}) was taken over")
            state = CampaignState(Path(out), self)
            state.prepare(retry_failed)  # again, under the lock: what a campaign just ended wrote
            return self._run(state, client, scheduler, workers, threads_per_run, progress, plot, log)
        finally:
            lock.release()

    def _run(self, state: "CampaignState", client: Client | None, scheduler: str | None, workers: int | None, threads_per_run: int, progress: bool, plot: bool,
             log: Callable[[str], None]) -> "CampaignState":
        out = state.out
        if client is None and scheduler is None:
            workers = workers or max(1, cores() // threads_per_run)
            if workers * threads_per_run > cores():
                log(f"warning: {workers} workers × {threads_per_run} threads per run on {cores()} cores: the same results, "
                    "but slower than one thread a core")
        if not state.todo:
            state.write_campaign()
            log(f"{len(state.rows)} runs already done in {out}, none to run")
        else:
            cluster = Cluster(client, scheduler, workers, log)  # an unreachable scheduler: refused, nothing written
            try:
                state.write_campaign()
                state.execute(cluster, threads_per_run, progress, log)
            finally:
                cluster.close()
        state.finish(plot)
        return state


class CampaignState:
    """What ``out`` holds of a campaign and what is left to run."""

    def __init__(self, out: Path, campaign: Campaign | FitCampaign) -> None:
        self.out = out
        self.campaign = campaign
        self.runs_dir = out / "runs"
        self.rows: dict[str, dict[str, Any]] = {}
        self.earlier: list[dict[str, Any]] = []
        self.todo: list[PlannedRun] = []
        self.last_write = 0.0

    # -- before: the folder, what it holds ---------------------------------------
    def prepare(self, retry_failed: bool) -> None:
        from grainlink.outdir import OutputFolder

        out = self.out
        previous = out / "campaign.json"
        OutputFolder(out, own=True).check()
        if out.is_dir() and not previous.is_file():
            entries = sorted(e for e in os.listdir(out) if not e.startswith("."))
            if entries:
                raise InputError(f"invalid --out: folder {out} already holds files ({', '.join(entries[:4])}) and no "
                                 "campaign (no campaign.json); choose another folder, or the folder of this campaign to go on")
        planned = {r.run_id for r in self.campaign.runs}
        old = None
        if previous.is_file():
            try:
                old = json.loads(previous.read_text())
                listed = old["runs"] + old.get("earlier_runs", [])
            except (OSError, ValueError, KeyError, TypeError) as e:
                raise InputError(f"invalid --out: {previous} is not a campaign grainlink can go on with ({e!r})") from None
            self.earlier = [r for r in listed if r.get("run_id") not in planned]
        if isinstance(old, dict) and old.get("spec", {}).get("kind") == "fit":
            raise InputError(f"invalid --out: folder {out} holds a fit (grainlink fit), not a campaign; choose another "
                             "folder")
        self.load_rows()
        self.todo = self.pending(self.campaign.runs, retry_failed)

    def load_rows(self) -> None:
        """The result columns of the runs in runs.parquet, by run_id."""
        keys = set(self.columns_of_keys())
        self.rows = {k: {c: v for c, v in r.items() if c not in keys and c not in ("run_id", "seed")}
                     for k, r in read_results(self.out).items()}

    def pending(self, runs: list[PlannedRun], retry_failed: bool) -> list[PlannedRun]:
        """Those of ``runs`` not done: no row (a whole folder without its row
        gets its row read back, and is done), failed or diverged if
        ``retry_failed``, or a row whose folder was removed."""
        todo = []
        for r in runs:
            row = self.rows.get(r.run_id)
            if row is None:
                # A run whose folder is whole but whose row was not written (the
                # campaign was killed between the two): its row is read back.
                done = finished_folder(self.runs_dir / r.run_id)
                if done is not None:
                    m = json.loads((self.runs_dir / r.run_id / "manifest.json").read_text())
                    self.rows[r.run_id] = row_from_folder(self.runs_dir / r.run_id, done, m.get("error"),
                                                          m.get("wall_time_s"), None)
                    continue
                todo.append(r)
            elif retry_failed and row.get("status") in ("failed", "diverged"):
                todo.append(r)
            elif row.get("status") != "failed" and finished_folder(self.runs_dir / r.run_id) is None:
                todo.append(r)  # its row is there but its folder was removed: run again
        return todo

    def columns_of_keys(self) -> list[str]:
        keys = list(self.campaign.keys)
        for r in self.earlier:
            keys += [k for k in r.get("values", {}) if k not in keys]
        return keys

    def write_campaign(self) -> None:
        c = self.campaign
        write_json(self.out / "campaign.json", {
            "format": CAMPAIGN_FORMAT, "grainlink_version": grainlink.__version__, "spec": c.spec.resolved_spec(),
            "runs": [{"run_id": r.run_id, "seed": r.seed, "values": r.values} for r in c.runs],
            "earlier_runs": self.earlier})

    # -- the table -----------------------------------------------------------------
    def table_rows(self) -> tuple[list[str], list[dict[str, Any]]]:
        """The columns and rows of runs.parquet: the runs planned, then the
        earlier ones, those done only."""
        listed = [{"run_id": r.run_id, **r.values, "seed": r.seed} for r in self.campaign.runs]
        listed += [{"run_id": r["run_id"], **r.get("values", {}), "seed": r.get("seed")} for r in self.earlier]
        rows = [{**p, **self.rows[p["run_id"]]} for p in listed if p["run_id"] in self.rows]
        return table_columns(self.columns_of_keys(), rows), rows

    def write_table(self) -> None:
        columns, rows = self.table_rows()
        write_table(self.out, columns, rows)
        self.last_write = time.monotonic()

    # -- running ------------------------------------------------------------------
    def execute(self, cluster: Cluster, threads_per_run: int, progress: bool, log: Callable[[str], None]) -> None:
        import sys

        from distributed import as_completed

        from grainlink.campaign_worker import execute_run

        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self._clean_parts()
        client = cluster.client
        base = str(self.campaign.spec.base.parent)
        source = str(self.campaign.spec.base)
        futures = {}
        for r in self.todo:
            task = {"run_id": r.run_id, "raw": r.raw, "base": base, "source": source, "runs": str(self.runs_dir.resolve()),
                    "threads": threads_per_run, "rerun": r.run_id in self.rows}
            f = client.submit(execute_run, task, key=f"grainlink-run-{r.run_id}-{uuid.uuid4().hex[:8]}", pure=False)
            futures[f] = r
        bar = None
        if progress and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=len(futures), unit="run", desc=self.campaign.spec.name, file=sys.stderr, dynamic_ncols=True)
        done, failed = 0, 0
        ac = as_completed(list(futures))
        dirty = False
        try:
            while not ac.is_empty():
                batch = ac.next_batch(block=False)
                if not batch:
                    # Rows not yet in the table go in once they are TABLE_SECONDS old.
                    if dirty and time.monotonic() - self.last_write >= TABLE_SECONDS:
                        self.write_table()
                        dirty = False
                    time.sleep(POLL_SECONDS)
                    continue
                for f in batch:
                    row = self._result(f)
                    f.release()
                    self.rows[futures[f].run_id] = row
                    done += 1
                    failed += row["status"] != "ok"
                dirty = True
                if time.monotonic() - self.last_write >= TABLE_SECONDS:
                    self.write_table()
                    dirty = False
                if bar is not None:
                    bar.update(len(batch))
                    bar.set_postfix(failed=failed, running=min(len(futures) - done, cluster.threads()), refresh=False)
        except KeyboardInterrupt:
            client.cancel([f for f in futures if not f.done()])
            self.write_table()
            raise
        finally:
            if bar is not None:
                bar.close()
        self.write_table()
        self._clean_parts()

    @staticmethod
    def _result(f: Future[dict[str, Any]]) -> dict[str, Any]:
        try:
            result: dict[str, Any] = f.result()
            return result
        except Exception as e:  # the worker died too often (KilledWorker), or the task could not be run
            return {"status": "failed", "error": f"{type(e).__name__}: {e}", "wall_s": None, "worker": None,
                    "grainlink_version": grainlink.__version__}

    def _clean_parts(self) -> None:
        """Removes the hidden part folders of this campaign's runs that a
        killed worker or campaign left (no run of it is going on)."""
        if not self.runs_dir.is_dir():
            return
        for e in os.listdir(self.runs_dir):
            if e.startswith(".") and (PART in e or ".old-" in e):
                shutil.rmtree(self.runs_dir / e, ignore_errors=True)

    def finish(self, plot: bool) -> None:
        self.write_table()
        if plot and self.rows:
            from grainlink.campaign_report import write_figure

            write_figure(self.out)

    # -- what it holds ------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows.values():
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out
