"""How the time per particle-step of `grainlink bench` goes with the size of
the sample (issue 6: O(N), flat from 1e3 to 1e6 discs). Each size runs
`--steps` steps (the compression's first steps, as `bench/compare`), fewer
for the largest so that a run does at most `--work` particle-steps (at least
30 steps), on 1 and 2 threads by turns; the table gives the median, the
spread, the time per disc-step and the median run's peak memory per disc
(the whole process: ≈ 33 MB of it is Python and the library, whatever the size).

    .venv/bin/python bench/scaling.py [--sizes 1000 10000 100000 250000 1000000] [--steps 1000]
                                      [--repeat 5] [--work 1e8] [--threads 1 2] [--out FILE.md]
                                      [--probe 24]

With `--probe W` (needs cargo) it then runs `benches/memory_probe.rs` at the
default sizes: a loop streaming as many bytes an item as the step does a
disc, with W square roots an item of arithmetic (24 take about as long at
1e3 as the step's own): how flat this machine lets a sweep over memory be.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
from compare import grainlink_rows  # noqa: E402  (the same runs by turns as bench/compare)


def flatness(ns: dict[int, dict[int, float]]) -> list[str]:
    """For each thread count, the slowest ns a disc-step over the fastest
    among the sizes (1.00×: flat), as lines of text; `ns[threads][discs]`."""
    out = []
    for threads, by_size in ns.items():
        slow, fast = max(by_size, key=by_size.get), min(by_size, key=by_size.get)
        out.append(f"{threads} thread{'s' if threads > 1 else ''}: slowest over fastest "
                   f"{by_size[slow] / by_size[fast]:.2f}× ({by_size[slow]:.1f} ns at {slow} discs, "
                   f"{by_size[fast]:.1f} ns at {fast}).")
    return out


def probe_line(stdout: str) -> str:
    """The result line of benches/memory_probe.rs's output (its last line
    that begins with "work")."""
    lines = [ln for ln in stdout.splitlines() if ln.startswith("work")]
    if not lines:
        raise ValueError(f"no result line in the memory probe's output: {stdout[-500:]!r}")
    return lines[-1]


def run_probe(work: int) -> str:
    """Runs the memory probe with `work` square roots an item; its result line."""
    root = Path(__file__).resolve().parent.parent
    r = subprocess.run(["cargo", "bench", "-q", "-p", "grainlink", "--bench", "memory_probe", "--", str(work)],
                       cwd=root, capture_output=True, text=True, check=True)
    return probe_line(r.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 250_000, 1_000_000], help="about how many discs")
    ap.add_argument("--steps", type=int, default=1000, help="steps of a run (fewer from work / discs)")
    ap.add_argument("--repeat", type=int, default=5, help="runs of each case (the table keeps the median)")
    ap.add_argument("--work", type=float, default=1e8, help="particle-steps a run does at most (but at least 30 steps)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="thread counts, run by turns")
    ap.add_argument("--out", type=Path, help="also write the table to this file (markdown)")
    ap.add_argument("--probe", type=int, metavar="W", help="then run benches/memory_probe.rs with W square roots an item")
    a = ap.parse_args()
    lines = ["| discs | steps | threads | M particle-steps/s | spread | ns a disc-step | peak B a disc | digest |",
             "|---:|---:|---:|---:|---:|---:|---:|---|"]
    ns: dict[int, dict[int, float]] = {t: {} for t in a.threads}
    for n in a.sizes:
        steps = min(a.steps, max(30, round(a.work / n)))
        for m in grainlink_rows(n, steps, a.repeat, tuple(a.threads)):
            rates = m["runs_particle_steps_per_s"]
            rate = m["particle_steps_per_s"]
            ns[m["threads"]][m["discs"]] = 1e9 / rate
            lines.append(f"| {m['discs']} | {steps} | {m['threads']} | {rate / 1e6:.2f} M | {rates[0] / 1e6:.2f}–"
                         f"{rates[-1] / 1e6:.2f} M | {1e9 / rate:.1f} | {m['peak_rss_bytes'] / m['discs']:.0f} | {m['state_digest']} |")
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    md = (f"Measured {stamp}, `bench/scaling.py`: {a.steps} steps (at most {a.work:.0e} particle-steps a run), "
          f"{a.repeat} runs a case by turns, medians.\n\n") + "\n".join(lines) + "\n\n" + "\n".join(flatness(ns)) + "\n"
    if a.probe is not None:
        md += (f"\nThe machine, in the same run (`benches/memory_probe.rs`, one thread, 288 bytes an item, best of 3): "
               f"{run_probe(a.probe)}.\n")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = a.out.with_suffix(".tmp")
        tmp.write_text(md)
        tmp.replace(a.out)
    print(md)


if __name__ == "__main__":
    main()
