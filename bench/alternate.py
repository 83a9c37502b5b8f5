"""Alternating runs of the lattice benchmark, for comparisons on a noisy machine.

On a VM whose speed drifts by 15–40 % from minute to minute, two builds or two
settings compared in separate sessions tell nothing. This runs every
configuration once per round, round after round, and prints for each the best
and the median particle-steps/s and the state digests (equal digests: bitwise
equal runs).

    python bench/alternate.py --discs 100000 --steps 300 --repeat 5 \\
        --config 1:avx512 --config 1:baseline --config 2:auto \\
        [--config /tmp/old-lattice-binary:1:auto]

A configuration is [BINARY:]THREADS:INSTRUCTION_SET; BINARY defaults to the
newest `target/release/deps/lattice-*` (build it with
`cargo bench -p grainlink --bench lattice --no-run`). Binaries older than the
vector lanes ignore the instruction set.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys


def newest_lattice_binary() -> str:
    root = os.path.join(os.path.dirname(__file__), "..", "target", "release", "deps")
    found = [p for p in glob.glob(os.path.join(root, "lattice-*")) if not p.endswith(".d") and os.access(p, os.X_OK)]
    if not found:
        sys.exit("no lattice benchmark binary: run `cargo bench -p grainlink --bench lattice --no-run` first")
    return max(found, key=os.path.getmtime)


def parse_config(text: str) -> tuple[str, int, str]:
    parts = text.split(":")
    if len(parts) == 2:
        parts = [newest_lattice_binary(), *parts]
    if len(parts) != 3 or not parts[1].isdigit() or parts[2] not in ("auto", "baseline", "avx2", "avx512"):
        sys.exit(f"invalid --config: got {text!r}, expected [BINARY:]THREADS:auto|baseline|avx2|avx512")
    return parts[0], int(parts[1]), parts[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--discs", type=int, default=100_000, help="about how many discs (default 100 000)")
    ap.add_argument("--steps", type=int, default=300, help="timed steps per run (default 300)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    ap.add_argument("--config", action="append", required=True, help="[BINARY:]THREADS:INSTRUCTION_SET, repeatable")
    a = ap.parse_args()
    configs = [parse_config(c) for c in a.config]
    results: dict[int, list[tuple[float, str]]] = {k: [] for k in range(len(configs))}
    for _ in range(a.repeat):
        for k, (binary, threads, isa) in enumerate(configs):
            args = [binary, str(a.discs), str(a.steps), str(threads)] + ([] if isa == "auto" else [isa])
            out = subprocess.run(args, capture_output=True, text=True, check=True).stdout
            report = json.loads(out.strip().splitlines()[-1])
            results[k].append((report["particle_steps_per_s"] / 1e6, report["state_digest"]))
    for k, (binary, threads, isa) in enumerate(configs):
        speeds = [s for s, _ in results[k]]
        digests = sorted({d for _, d in results[k]})
        print(f"{os.path.basename(binary)} threads={threads} {isa:8s} best {max(speeds):6.2f} M  median {statistics.median(speeds):6.2f} M  "
              f"({len(speeds)} runs) digest {' '.join(digests)}")


if __name__ == "__main__":
    main()
