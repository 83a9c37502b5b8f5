"""The benchmark scripts: bench/scaling.py (time per particle-step against
size) and bench/peers/compare.py's grainlink runs and table (the peers
themselves are not installed here)."""

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scaling_gives_a_row_per_size_and_thread_count_and_the_same_bits_on_one_and_two_threads(tmp_path):
    out = tmp_path / "scaling.md"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "scaling.py"), "--sizes", "100", "5000", "--steps", "60",
                        "--repeat", "1", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = [line.split("|")[1:-1] for line in out.read_text().splitlines() if re.match(r"\| \d", line)]
    assert [(int(c[0]), int(c[1]), int(c[2])) for c in rows] == [(100, 60, 1), (100, 60, 2), (5041, 60, 1), (5041, 60, 2)]
    for c in rows:
        rate = float(c[3].strip().rstrip(" M")) * 1e6
        # ns a disc-step is the inverse of the rate (to the table's rounding).
        assert abs(float(c[5]) - 1e9 / rate) <= 0.05 + 1e-3 * 1e9 / rate
    # 5 041 discs: every loop split on 2 threads, and the same digest as on 1.
    assert rows[2][7] == rows[3][7] and rows[0][7] == rows[1][7]
    assert out.read_text() in r.stdout
    # How far from flat, per thread count: the slower size's ns over the faster's.
    for threads in (1, 2):
        ns = {int(c[0]): float(c[5]) for c in rows if int(c[2]) == threads}
        line = next(x for x in out.read_text().splitlines() if x.startswith(f"{threads} thread"))
        ratio = float(re.search(r"fastest (\d+\.\d+)×", line).group(1))
        assert abs(ratio - max(ns.values()) / min(ns.values())) <= 0.01 + 0.002 * ratio, line


def test_flatness_names_the_slowest_and_fastest_sizes():
    scaling = load(ROOT / "bench" / "scaling.py")
    lines = scaling.flatness({1: {1000: 26.0, 10_000: 28.6, 1_000_000: 42.4}, 2: {10_000: 20.8, 1_000_000: 22.2}})
    assert lines == ["1 thread: slowest over fastest 1.63× (42.4 ns at 1000000 discs, 26.0 ns at 1000).",
                     "2 threads: slowest over fastest 1.07× (22.2 ns at 1000000 discs, 20.8 ns at 10000)."]


def test_the_memory_probes_result_line_is_found_in_its_output_and_its_absence_is_an_error():
    scaling = load(ROOT / "bench" / "scaling.py")
    out = ("288 bytes an item (12 arrays read, 12 read and written), blocks of 64, software prefetch 0 blocks ahead\n"
           "work 24 square roots an item, ns an item-step at 1000: 25.4, 1000000: 36.7; slowest over fastest 1.44x\n")
    assert scaling.probe_line(out) == "work 24 square roots an item, ns an item-step at 1000: 25.4, 1000000: 36.7; slowest over fastest 1.44x"
    with pytest.raises(ValueError, match="no result line"):
        scaling.probe_line("error: could not compile\n")


def test_compare_runs_grainlink_on_one_and_two_threads_by_turns_and_keeps_each_pairs_ratio(monkeypatch):
    compare = load(ROOT / "bench" / "peers" / "compare.py")
    calls = []
    rates = {1: iter([10e6, 8e6, 12e6]), 2: iter([17e6, 16e6, 15e6])}

    def fake(discs, steps, threads):
        calls.append(threads)
        return {"code": "grainlink", "discs": discs, "threads": threads, "particle_steps_per_s": next(rates[threads])}

    monkeypatch.setattr(compare, "run_grainlink", fake)
    one, two = compare.grainlink_rows(1000, 10, 3)
    assert calls == [1, 2, 1, 2, 1, 2]
    assert one["particle_steps_per_s"] == 10e6 and two["particle_steps_per_s"] == 16e6  # the medians
    # Each 2-thread run over the 1-thread run just before it: 1.7, 2.0, 1.25.
    assert two["pair_gains"] == [1.25, 1.7, 2.0]


def test_compare_table_gives_the_ratios_to_grainlinks_one_thread_and_the_second_threads_gain():
    compare = load(ROOT / "bench" / "peers" / "compare.py")
    base = {"version": "v", "model": "m", "discs": 1000, "bonds": 2945, "steps": 10, "wall_s": 1.0, "peak_rss_bytes": 2**20}
    rows = [
        {**base, "code": "grainlink", "threads": 1, "particle_steps_per_s": 10e6},
        {**base, "code": "grainlink", "threads": 2, "particle_steps_per_s": 17e6, "pair_gains": [1.5, 1.7, 1.8]},
        {**base, "code": "LAMMPS", "threads": 1, "particle_steps_per_s": 1e6},
    ]
    table = compare.table(rows)
    assert "(1.70× from the 2nd thread; pairs: median 1.70×, 1.50–1.80)" in table
    assert table.splitlines()[-1].endswith("| 10.0 |")
