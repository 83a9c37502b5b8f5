"""Runs grainlink and its peers on the same problem (`lattice.py`) and
prints the table of docs/performance.md. Called by `bench/compare`, which
installs the peers first.

    python bench/peers/compare.py [--sizes 1000 10000 100000] [--steps 1000] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
LAMMPS_VENV = ROOT / "bench" / ".venv-lammps"


def measured(cmd: list[str], env: dict | None = None, timeout: float = 3600.0) -> str:
    """Runs `cmd` in this folder; returns its stdout."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=HERE, env=env)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise RuntimeError(f"{cmd[0]} took longer than {timeout:.0f} s")
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err[-2000:]}")
    return out


def result_line(out: str) -> dict:
    for line in out.splitlines()[::-1]:
        line = line.strip()
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"no result in the output:\n{out[-2000:]}")


def run_grainlink(discs: int, steps: int, threads: int) -> dict:
    exe = str(Path(sys.executable).with_name("grainlink"))
    out = measured([exe, "bench", "--discs", str(discs), "--steps", str(steps), "--threads", str(threads), "--json"])
    r = json.loads(out)
    from importlib.metadata import version
    return {**r, "code": "grainlink", "version": version("grainlink"), "peak_rss_bytes": r["peak_rss_bytes"],
            "model": "the paper's law (Eq. 4), paraboloid rupture, viscous Coulomb contacts, local damping"}


def run_lammps(discs: int, steps: int, dt: float) -> dict:
    env = {**os.environ, "LD_LIBRARY_PATH": f"{LAMMPS_VENV / 'lib'}:{os.environ.get('LD_LIBRARY_PATH', '')}"}
    out = measured([str(LAMMPS_VENV / "bin" / "python"), "peer_rss.py", "lammps_bpm.py", str(discs), str(steps), repr(dt)], env=env)
    return result_line(out)


def run_yade(discs: int, steps: int, dt: float) -> dict:
    out = measured(["python3", "peer_rss.py", "--", "yade", "-n", "-x", "-j1", "yade_cohesive.py", str(discs), str(steps), repr(dt)])
    return result_line(out)


def run_esys(discs: int, steps: int, dt: float) -> dict:
    mpi = ["mpirun", "--allow-run-as-root", "-np", "2"] if os.geteuid() == 0 else ["mpirun", "-np", "2"]
    out = measured(["python3", "peer_rss.py", "--", *mpi, "esysparticle", "esys_rotbond.py", str(discs), str(steps), repr(dt)])
    return result_line(out)


def header(stamp: str, steps: int, rows: list[dict], repeat, repeat_large, repeat_grainlink="?", commit="?", by_turns=True) -> str:
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    return (f"Measured {stamp} on {os.cpu_count()} cores ({cpu}), grainlink at commit {commit}, {steps} steps, "
            f"dt = {rows[0]['dt_s']:.3e} s; each row the median of its runs: the peers {repeat} runs below 100 000 discs "
            f"and {repeat_large} from there, grainlink {repeat_grainlink} at every size (a few seconds each)"
            f"{', on 1 and 2 threads by turns (a pair: a 1-thread run and the 2-thread run after it)' if by_turns else ''}; "
            f"the spread is the slowest and the fastest run.\n\n")


def commit() -> str:
    """The checked-out commit of this tree, marked + when it has uncommitted changes (results aside)."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    head = git("rev-parse", "--short", "HEAD") or "?"
    return head + ("+" if git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!bench/results") else "")


def table(rows: list[dict]) -> str:
    head = "| code | version | model | N | bonds | steps | threads | wall s | particle-steps/s | spread | peak RSS MiB | grainlink (1 thread) ÷ code |\n"
    head += "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    ours = {r["discs"]: r["particle_steps_per_s"] for r in rows if r["code"] == "grainlink" and r["threads"] == 1}
    lines = []
    for r in rows:
        if r["code"] == "grainlink":
            gain = r["particle_steps_per_s"] / ours.get(r["discs"], float("nan"))
            pairs = r.get("pair_gains")
            paired = f"; pairs: median {pairs[len(pairs) // 2]:.2f}×, {pairs[0]:.2f}–{pairs[-1]:.2f}" if pairs else ""
            ratio = "—" if r["threads"] == 1 else f"({gain:.2f}× from the 2nd thread{paired})"
        else:
            ratio = f"{ours.get(r['discs'], float('nan')) / r['particle_steps_per_s']:.1f}"
        runs = r.get("runs_particle_steps_per_s") or [r["particle_steps_per_s"]]
        spread = f"{min(runs) / 1e6:.2f}–{max(runs) / 1e6:.2f} M" if len(runs) > 1 else "—"
        lines.append(f"| {r['code']} | {r['version']} | {r['model']} | {r['discs']} | {r['bonds']} | {r['steps']} | {r['threads']} | "
                     f"{r['wall_s']:.2f} | {r['particle_steps_per_s'] / 1e6:.2f} M | {spread} | {r['peak_rss_bytes'] / 2**20:.0f} | {ratio} |")
    return head + "\n".join(lines) + "\n"


def report(r: dict) -> None:
    print(f"{r['code']} N={r['discs']} threads={r['threads']}: {r['particle_steps_per_s'] / 1e6:.2f} M p-s/s", file=sys.stderr)


def median_row(runs: list[dict]) -> dict:
    """The median run, with every run's particle-steps/s beside it."""
    runs = sorted(runs, key=lambda r: r["particle_steps_per_s"])
    return {**runs[len(runs) // 2], "runs_particle_steps_per_s": [r["particle_steps_per_s"] for r in runs]}


def grainlink_rows(discs: int, steps: int, repeat: int, threads: tuple[int, ...] = (1, 2)) -> list[dict]:
    """grainlink on each thread count, run by turns (1, 2, 1, 2, ...) so
    that the host's drift over minutes (±30 % on a VM) falls on all alike;
    a row per thread count, the later ones also keeping the median of each
    turn's ratio to the first count's run (`pair_gains`)."""
    runs: dict[int, list[dict]] = {t: [] for t in threads}
    for _ in range(repeat):
        for t in threads:
            runs[t].append(run_grainlink(discs, steps, t))
            report(runs[t][-1])
    first = runs[threads[0]]
    rows = [median_row(first)]
    for t in threads[1:]:
        pairs = sorted(b["particle_steps_per_s"] / a["particle_steps_per_s"] for a, b in zip(first, runs[t]))
        rows.append({**median_row(runs[t]), "pair_gains": pairs})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000], help="about how many discs (square lattices)")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps of every code")
    ap.add_argument("--codes", nargs="+", default=["grainlink", "lammps", "yade", "esys"], help="codes to run (grainlink on 1 and 2 threads)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each case; the table keeps the median (timings on a VM vary by 15-30%%)")
    ap.add_argument("--repeat-large", type=int, default=1, help="runs of each case from 100 000 discs (the peers take minutes there)")
    ap.add_argument("--repeat-grainlink", type=int, default=5, help="runs of grainlink's cases, at every size")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "compare.json")
    ap.add_argument("--render", action="store_true", help="only print the table of the results already in --out")
    a = ap.parse_args()
    if a.render:
        saved = json.loads(a.out.read_text())
        print(header(saved["measured"], saved["steps"], saved["rows"], saved.get("repeat", "?"), saved.get("repeat_large", "?"),
                     saved.get("repeat_grainlink", "?"), saved.get("commit", "?"), saved.get("grainlink_by_turns", False)) + table(saved["rows"]))
        return
    at = commit()  # before the runs: the tree they measure
    rows = []
    for n in a.sizes:
        dt = run_grainlink(n, 1, 1)["dt_s"]  # the peers run at grainlink's time step
        for code in a.codes:
            if code == "grainlink":
                rows += grainlink_rows(n, a.steps, a.repeat_grainlink)
                continue
            runs = []
            for _ in range(a.repeat if n < 100_000 else a.repeat_large):
                runs.append({"lammps": run_lammps, "yade": run_yade, "esys": run_esys}[code](n, a.steps, dt))
                report(runs[-1])
            rows.append(median_row(runs))
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    md = header(stamp, a.steps, rows, a.repeat, a.repeat_large, a.repeat_grainlink, at) + table(rows)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps({"measured": stamp, "commit": at, "steps": a.steps, "repeat": a.repeat, "repeat_large": a.repeat_large,
                               "repeat_grainlink": a.repeat_grainlink, "grainlink_by_turns": True, "rows": rows}, indent=2) + "\n")
    tmp.replace(a.out)
    a.out.with_suffix(".md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
