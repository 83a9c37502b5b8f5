"""Speed of the material tests (grainlink.material_tests) at 1e4 discs, one
thread: a compacted sample (generator "compacted", made by `grainlink sample`,
radii uniform in [1, 2] mm, compacted at 1e5 Pa, seed 1) through ``ucs`` to
80% of the peak past it (the tests' default stop), a square by default
(``--aspect`` height / width), and a compacted disc-shaped sample of about
as many discs through ``brazilian``. Prints, for each, the sample's making
time, the test's wall time, its user CPU time, the steps and particle-steps/s
(discs × steps / wall), the load average beside them, and the results (peak,
E, cracks); the last line is the JSON of it all.

    python bench/material_tests.py [--discs 10000] [--aspect 1] [--threads 1] [--only ucs|brazilian]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from grainlink.material_tests import TestSettings, brazilian, load_sample, ucs
from grainlink.materials import BondMaterial

#: The sample's radii (m) and compaction stress (Pa), as bench/genesis.py.
RADIUS_MIN, RADIUS, CONFINING, SEED = 0.001, 0.002, 1e5, 1
#: Area (m²) the generator gives a disc of these radii: the mean disc area
#: π (r_min² + r_min r_max + r_max²)/3 over the packing fraction 0.84
#: (grainlink.genesis.PACKING_FRACTION, which sets the count from the region).
AREA_PER_DISC = math.pi * (RADIUS_MIN**2 + RADIUS_MIN * RADIUS + RADIUS**2) / 3 / 0.84


def sample_toml(shape: str, discs: int, aspect: float) -> str:
    """The SAMPLE.toml of a compacted rectangle (height = aspect × width) or
    disc holding about ``discs`` discs."""
    area = discs * AREA_PER_DISC
    if shape == "disc":
        size = f"diameter = {math.sqrt(4 * area / math.pi):.6g}"
    else:
        width = math.sqrt(area / aspect)
        size = f"width = {width:.6g}\nheight = {aspect * width:.6g}"
    return (f"[scenario]\nseed = {SEED}\n\n[sample]\ngenerator = \"compacted\"\nshape = \"{shape}\"\n{size}\n"
            f"radius_min = {RADIUS_MIN}\nradius = {RADIUS}\ndistribution = \"uniform\"\n"
            f"confining_stress = {CONFINING}\nlength = 0.06\n")


def make_sample(work: Path, name: str, shape: str, discs: int, aspect: float) -> tuple[Path, float]:
    """Writes SAMPLE.toml and runs `grainlink sample` on it; returns the folder and the wall time (s)."""
    toml = work / f"{name}.toml"
    toml.write_text(sample_toml(shape, discs, aspect))
    folder = work / name
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "grainlink", "sample", str(toml), "--out", str(folder)], check=True,
                   stdout=subprocess.DEVNULL)
    return folder, time.perf_counter() - t


def timed(test, sample, material, settings) -> tuple:
    """The test's result, its wall time and its user CPU time (s)."""
    cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    t = time.perf_counter()
    r = test(sample, material, settings=settings)
    return r, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_utime - cpu


def report(name: str, sample, result, making: float, wall: float, cpu: float, load: tuple) -> dict:
    s = result.summary
    row = {"test": name, "discs": len(sample), "bonds": int(len(sample.bonds)), "sample_making_s": making,
           "steps": s["steps"], "wall_s": wall, "user_cpu_s": cpu, "load_average_1min_before_after": load,
           "particle_steps_per_s": len(sample) * s["steps"] / wall, "peak_stress_Pa": s["peak_stress_Pa"],
           "strain_at_peak": s["strain_at_peak"], "youngs_modulus_Pa": s["youngs_modulus_Pa"],
           "cracks": s["cracks"]["total"], "stopped_by": s["stopped_by"],
           "strain_rate_per_s": s["settings"]["strain_rate_per_s"], "inertial_number": s["inertial_number"]}
    print(f"{name}: {row['discs']} discs ({row['bonds']} bonds, made in {making:.1f} s), {row['steps']} steps in "
          f"{wall:.1f} s wall, {cpu:.1f} s user CPU, {row['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s, load "
          f"average {load[0]:.1f} → {load[1]:.1f}; peak {row['peak_stress_Pa'] / 1e6:.3f} MPa at strain "
          f"{row['strain_at_peak']:.4g}, {row['cracks']} cracks, stopped by {row['stopped_by']}", flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--discs", type=int, default=10_000, help="about this many discs in each sample")
    ap.add_argument("--aspect", type=float, default=1.0, help="height / width of the ucs sample")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--only", choices=("ucs", "brazilian"), default=None)
    args = ap.parse_args()
    settings = TestSettings(threads=args.threads)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for name, test, shape in (("ucs", ucs, "rectangle"), ("brazilian", brazilian, "disc")):
            if args.only not in (None, name):
                continue
            folder, making = make_sample(Path(d), name, shape, args.discs, args.aspect)
            sample, length = load_sample(folder)  # the paper's bonds, L as the sample sets it
            material = BondMaterial() if length is None else BondMaterial(length=length)
            before = os.getloadavg()[0]
            r, wall, cpu = timed(test, sample, material, settings)
            rows.append(report(name, sample, r, making, wall, cpu, (before, os.getloadavg()[0])))
    print(json.dumps({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                      "threads": args.threads, "runs": rows}))


if __name__ == "__main__":
    main()
