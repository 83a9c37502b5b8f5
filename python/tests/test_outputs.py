"""Output folders, restarts, temporaries, divergence, strict JSON, progress
bars (the reliability issue, #16): each test is named after what broke."""

import json
import math
import os
import pty
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import grainlink as gl
from grainlink.io import write_json

ROOT = Path(__file__).resolve().parents[2]
INTACT = ROOT / "examples" / "delenne2002_intact.toml"
SETTLING = ROOT / "examples" / "settling_under_gravity.toml"


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "grainlink.cli", *map(str, args)], capture_output=True, text=True, **kw)


def strict(text: str):
    def refuse(name):
        raise ValueError(f"{name} in a JSON file")

    return json.loads(text, parse_constant=refuse)


def listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def scenario(tmp_path: Path, name: str = "s.toml", base: Path = INTACT, **replace) -> Path:
    text = base.read_text()
    for a, b in replace.items():
        text = text.replace(a.replace("__", " "), b)
    p = tmp_path / name
    p.write_text(text)
    return p


def small(tmp_path: Path, steps: int | None = None, name: str = "s.toml") -> Path:
    """The paper's intact sample compressed 10× slower, a row every 50 steps,
    flushes every 0.05 s: about 350 000 steps, 3 to 4 s on one core, with
    ruptures (events). Long enough that the kill points of the resume test
    (each about 20% of the run apart) are each seen by several flushes."""
    text = INTACT.read_text().replace("velocity = [0.0, -0.01]", "velocity = [0.0, -0.001]")
    text = text.replace("every = 200", "every = 50\nflush_seconds = 0.05")
    if steps is not None:
        text = text.replace("[stop]\n", f"[stop]\nmax_steps = {steps}\n")
    p = tmp_path / name
    p.write_text(text)
    return p


# One invocation of every command that writes a folder, fast enough when it is refused up front.
COMMANDS = {
    "run": lambda out, tmp: ["run", INTACT, "--out", out, "--quiet"],
    "compress": lambda out, tmp: ["compress", "--out", out, "--quiet"],
    "doublet": lambda out, tmp: ["doublet", "traction", "--out", out],
    "envelope": lambda out, tmp: ["envelope", "--out", out, "--paths", "4"],
    "calibrate": lambda out, tmp: ["calibrate", tmp / "measurements", "--out", out],
    "reproduce": lambda out, tmp: ["reproduce", "delenne2002", "--out", out, "--no-movies", "--no-checks", "--quiet"],
}


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_that_holds_files_is_refused_untouched_by_every_command(command, tmp_path):
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / "keep.txt").write_text("mine")
    (out / "sub" / "x.csv").write_text("1,2\n")
    before = listing(out)
    entries = sorted(os.listdir(tmp_path))
    r = cli(*COMMANDS[command](out, tmp_path))
    assert r.returncode == 2, r.stderr
    assert str(out) in r.stderr and "--overwrite" in r.stderr and "Traceback" not in r.stderr
    assert listing(out) == before
    assert sorted(os.listdir(tmp_path)) == entries, "nothing created beside it"


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", ["file", "under_file"])
def test_out_naming_a_file_or_a_path_under_a_file_is_refused_up_front(command, case, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("mine")
    out = f if case == "file" else f / "deeper" / "out"
    r = cli(*COMMANDS[command](out, tmp_path))
    assert r.returncode == 2, r.stderr
    assert str(f) in r.stderr and "Traceback" not in r.stderr
    assert f.read_text() == "mine" and sorted(os.listdir(tmp_path)) == ["a_file"]


@pytest.mark.skipif(os.geteuid() == 0, reason="as root chmod does not stop writes; the path-under-a-file case covers the refusal")
def test_an_unwritable_out_is_refused_up_front(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        r = cli("run", INTACT, "--out", ro / "out", "--quiet")
        assert r.returncode == 2 and str(ro) in r.stderr and "not writable" in r.stderr
        r = cli("doublet", "traction", "--out", ro)
        assert r.returncode == 2 and "not writable" in r.stderr
    finally:
        ro.chmod(0o700)


def test_reproduce_refuses_a_bad_out_before_its_first_case(tmp_path):
    # It used to compute the intact case, then fail writing it with a traceback.
    f = tmp_path / "f"
    f.write_text("")
    t0 = time.time()
    r = cli("reproduce", "delenne2002", "--out", f / "out", "--no-movies", "--no-checks", "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr and time.time() - t0 < 20


def test_overwrite_replaces_the_folder_as_a_whole(tmp_path):
    out = tmp_path / "out"
    assert cli("run", SETTLING, "--out", out, "--quiet").returncode == 0
    stale = out / "vtk" / "grains_9999999999.vtu"
    stale.write_text("from an older run")
    (out / "notes.txt").write_text("old")
    r = cli("run", SETTLING, "--out", out, "--quiet", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert not stale.exists() and not (out / "notes.txt").exists()
    assert gl.Results(out).manifest["status"] == "finished"
    assert sorted(os.listdir(tmp_path)) == ["out"], "no sibling left"
    # The other commands too (the doublet is fast).
    d = tmp_path / "d"
    assert cli("doublet", "traction", "--out", d).returncode == 0
    (d / "old.png").write_text("x")
    r = cli("doublet", "traction", "--out", d, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(d)) == ["curve.csv", "curve.png", "summary.json"]
    assert str(d / "summary.json") in r.stdout, "the paths printed are those of --out, not of the sibling"


def test_overwrite_refuses_to_replace_the_folder_holding_its_scenario(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    sc = scenario(out, base=SETTLING)
    r = cli("run", sc, "--out", out, "--quiet", "--overwrite")
    assert r.returncode == 2 and "holds the input" in r.stderr and sc.is_file()


def _popen(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "grainlink.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


def _last_step(path: Path) -> int:
    try:
        return int(path.read_text().splitlines()[-1].split(",")[1])
    except (OSError, IndexError, ValueError):
        return -1


def _state_step(path: Path) -> int:
    try:
        return json.loads(path.read_text())["engine"]["step"]
    except (OSError, ValueError, KeyError):
        return -1


def test_a_run_killed_during_overwrite_leaves_the_old_folder_and_sigint_swaps_the_new_one_in(tmp_path):
    sc = small(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    p = _popen(["run", sc, "--out", out, "--quiet", "--overwrite"])
    sibling = tmp_path / f".out.new-{p.pid}"
    while _last_step(sibling / "series.csv") < 5000:
        assert p.poll() is None, p.communicate()
        time.sleep(0.01)
    p.kill()
    p.wait()
    assert sorted(os.listdir(out)) == ["old.txt"], "SIGKILL: the old folder as it was"
    # The next --overwrite removes the dead run's sibling; Ctrl-C swaps the interrupted run in.
    p = _popen(["run", sc, "--out", out, "--quiet", "--overwrite"])
    sibling = tmp_path / f".out.new-{p.pid}"
    while _last_step(sibling / "series.csv") < 5000:
        assert p.poll() is None, p.communicate()
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert f"--restart {out / 'state.json'} --out {out}" in err
    assert gl.Results(out).manifest["status"] == "interrupted" and not (out / "old.txt").exists()
    assert sorted(os.listdir(tmp_path)) == ["out", "s.toml"]


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The small scenario run uninterrupted."""
    tmp = tmp_path_factory.mktemp("straight")
    sc = small(tmp)
    r = cli("run", sc, "--out", tmp / "A", "--quiet")
    assert r.returncode == 0, r.stderr
    return sc, tmp / "A"


def _same_files(a: Path, b: Path) -> None:
    for name in ("series.csv", "events.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    # state.json holds no wall time: its content is the same, byte for byte.
    assert (a / "state.json").read_bytes() == (b / "state.json").read_bytes()


def _stopped_at(p, when) -> bool:
    """True with the process stopped (SIGSTOP) where ``when`` holds; the
    condition is read again once it is stopped, so that no file is written
    between the check and the signal that follows (the kill used to land,
    on a loaded machine, after the state had caught up with the series)."""
    if not when():
        return False
    p.send_signal(signal.SIGSTOP)
    time.sleep(0.05)  # a write in flight when it stopped is then visible
    if when():
        return True
    p.send_signal(signal.SIGCONT)
    return False


def test_a_run_interrupted_and_resumed_in_place_gives_the_uninterrupted_files_bitwise(straight, tmp_path):
    # SIGINT and SIGKILL at several points of one run, each time resumed in
    # place (--restart B/state.json --out B); a SIGKILL that lands when the
    # series is ahead of the state leaves rows the resume must drop.
    sc, a = straight
    total = _last_step(a / "series.csv")
    b = tmp_path / "B"
    series, state = b / "series.csv", b / "state.json"
    stages = [
        (signal.SIGINT, lambda: _last_step(series) >= 0.15 * total),
        (signal.SIGKILL, lambda: _last_step(series) >= 0.35 * total and _last_step(series) > _state_step(state) > 0.2 * total),
        (signal.SIGKILL, lambda: _state_step(state) >= 0.55 * total),
        (signal.SIGINT, lambda: _last_step(series) >= 0.75 * total),
        (None, None),
    ]
    restart: list = []
    dropped = False
    for sig, when in stages:
        p = _popen(["run", sc, "--out", b, "--quiet", *restart])
        while sig is not None and not _stopped_at(p, when):
            assert p.poll() is None, f"the run ended before the kill point: {p.communicate()}"
            time.sleep(0.005)
        if sig is not None:
            p.send_signal(sig)
            p.send_signal(signal.SIGCONT)
        _, err = p.communicate(timeout=120)
        assert p.returncode == {signal.SIGINT: 130, signal.SIGKILL: -9, None: 0}[sig], err
        if sig is signal.SIGKILL:
            dropped |= _last_step(series) > _state_step(state)
        restart = ["--restart", state]
    assert dropped, "a SIGKILL left rows after the state's step"
    _same_files(a, b)
    m = gl.Results(b).manifest
    assert m["status"] == "finished" and m["steps"] == total


def test_a_restart_in_place_keeps_the_history_of_series_and_events(straight, tmp_path):
    # It used to replace series.csv: 151 rows became 44.
    sc, a = straight
    b = tmp_path / "B"
    assert cli("run", small(tmp_path, 40_000, "short.toml"), "--out", b, "--quiet").returncode == 0
    rows = (b / "series.csv").read_text().splitlines()
    r = cli("run", sc, "--restart", b / "state.json", "--out", b, "--quiet")
    assert r.returncode == 0, r.stderr
    full = (b / "series.csv").read_text().splitlines()
    assert full[:len(rows)] == rows and len(full) > len(rows)
    _same_files(a, b)
    # A restart into a new folder writes the same continuing files (the history from the state's folder).
    c = tmp_path / "C"
    assert cli("run", small(tmp_path, 40_000, "short.toml"), "--out", tmp_path / "B0", "--quiet").returncode == 0
    r = cli("run", sc, "--restart", tmp_path / "B0" / "state.json", "--out", c, "--quiet")
    assert r.returncode == 0, r.stderr
    _same_files(a, c)
    assert (tmp_path / "B0" / "series.csv").read_text().splitlines() == rows, "the source folder untouched"


def test_a_restart_from_a_lone_state_starts_its_series_at_the_states_step(tmp_path):
    b = tmp_path / "B"
    assert cli("run", small(tmp_path, 3000), "--out", b, "--quiet").returncode == 0
    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(b / "state.json", lone / "state.json")
    r = cli("run", small(tmp_path, 5000, "t.toml"), "--restart", lone / "state.json", "--out", tmp_path / "C", "--quiet")
    assert r.returncode == 0, r.stderr
    steps = gl.Results(tmp_path / "C").series["step"]
    assert steps[0] == 3000 and steps[-1] == 5000


def test_a_restart_drops_the_snapshots_written_after_its_state(tmp_path):
    sc = small(tmp_path, 12_000)
    b = tmp_path / "B"
    assert cli("run", sc, "--out", b, "--quiet").returncode == 0
    late = b / "vtk" / "grains_0000099000.vtu"
    shutil.copy(b / "vtk" / "grains_0000005000.vtu", late)
    assert cli("run", small(tmp_path, 20_000, "t.toml"), "--restart", b / "state.json", "--out", b, "--quiet").returncode == 0
    assert not late.exists()
    steps = [int(Path(f).stem.split("_")[1]) for _, f, _ in gl.Results(b).snapshots]
    assert steps == sorted(steps) and steps[0] == 0 and steps[-1] == 20_000 and 12_000 in steps


def test_a_restart_removes_the_temporaries_a_kill_left(tmp_path):
    b = tmp_path / "B"
    assert cli("run", small(tmp_path, 2000), "--out", b, "--quiet").returncode == 0
    tmps = [b / ".series.csv.ab12cd_9.tmp.csv", b / ".state.json.x7y8z9w0.tmp.json", b / "vtk" / ".grains_1.vtu.qwertyui.tmp.vtu"]
    for t in tmps:
        t.write_text("half")
    (b / ".mine").write_text("not ours")
    assert cli("run", small(tmp_path, 4000), "--restart", b / "state.json", "--out", b, "--quiet").returncode == 0
    assert not any(t.exists() for t in tmps) and (b / ".mine").exists()


@pytest.fixture(scope="module")
def state_file(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("state")
    r = cli("run", small(tmp, 2000), "--out", tmp / "run", "--quiet")
    assert r.returncode == 0, r.stderr
    return tmp / "run" / "state.json"


def _refused(tmp_path, state: Path, *phrases, sc=None):
    out = tmp_path / "out"
    r = cli("run", sc or small(tmp_path, 4000), "--restart", state, "--out", out, "--quiet")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and str(state) in r.stderr
    for ph in phrases:
        assert ph in r.stderr, r.stderr
    assert not out.exists(), "nothing written"
    return r.stderr


def _rewrite(tmp_path, state_file, change, redigest=True) -> Path:
    from grainlink.runner import _sha256

    s = json.loads(state_file.read_text())
    change(s)
    if redigest:
        s["digest"] = _sha256({k: v for k, v in s.items() if k != "digest"})
    p = tmp_path / "edited.json"
    p.write_text(json.dumps(s))
    return p


def test_a_restart_under_another_scenario_is_refused_saying_what_differs(tmp_path, state_file):
    # A 33-disc state under the settling scenario used to run, exit 0.
    _refused(tmp_path, state_file, "another scenario", "sample.generator", sc=SETTLING)
    other = scenario(tmp_path, "o.toml", base=small(tmp_path), **{"local_damping = 0.7": "local_damping = 0.5"})
    _refused(tmp_path, state_file, "damping.local_damping: the state's 0.7, the scenario's 0.5", sc=other)
    _refused(tmp_path, state_file, "platens.1.velocity: the state's [0.0, -0.001], the scenario's [0.0, -0.01]", sc=INTACT)
    # A 1500-disc state under the 33-disc scenario.
    big = scenario(tmp_path, "big.toml", base=ROOT / "examples" / "random_packing_compression.toml",
                   **{"count = 2000": "count = 1500", "max_steps = 200000": "max_steps = 20", "[output]": "[output]\nvtk = false"})
    assert cli("run", big, "--out", tmp_path / "big", "--quiet").returncode == 0
    _refused(tmp_path, tmp_path / "big" / "state.json", "the state has 1500 grains, the scenario 33", "sample.generator", sc=INTACT)


def test_a_restart_may_change_the_stop_conditions_outputs_and_threads(tmp_path, state_file):
    sc = scenario(tmp_path, "ok.toml", base=small(tmp_path), **{"every = 50": "every = 100\nvtk = false", "[stop]\n": "[stop]\nmax_steps = 3000\n",
                                                                "[damping]": "[time]\nthreads = 2\n\n[damping]", "intact": "renamed"})
    r = cli("run", sc, "--restart", state_file, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 0, r.stderr


def test_a_state_edited_by_hand_is_refused(tmp_path, state_file):
    text = state_file.read_text().replace('"step":2000', '"step":2001', 1)
    p = tmp_path / "edited.json"
    p.write_text(text)
    _refused(tmp_path, p, "digest")


def test_a_state_missing_a_key_is_refused(tmp_path, state_file):
    # It used to end in KeyError.
    _refused(tmp_path, _rewrite(tmp_path, state_file, lambda s: s.pop("runner"), redigest=False), "lacks the keys runner")
    _refused(tmp_path, _rewrite(tmp_path, state_file, lambda s: s["engine"].pop("grains")), "grains")


def test_a_state_from_another_version_is_refused(tmp_path, state_file):
    def older(s):
        s["grainlink_version"] = "0.0.1"

    _refused(tmp_path, _rewrite(tmp_path, state_file, older), "grainlink 0.0.1", gl.__version__)


@pytest.mark.parametrize("content,phrase", [(b"\xff\xfe{}", "UTF-8"), (b"{not json", "not JSON"),
                                            (b'{"format": NaN}', "not JSON"), (b"[1, 2]", "format")])
def test_a_state_that_is_not_utf8_or_not_json_is_refused(tmp_path, content, phrase):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    _refused(tmp_path, p, phrase)


def test_a_diverged_run_exits_3_with_its_outputs_so_far_and_status_diverged(tmp_path):
    # Gravity of 1e300 m/s² is a valid number, and makes the state non-finite
    # within a few steps (a platen too fast is refused before the run: its
    # motion per step is known from the input, test_bad_input.py).
    sc = scenario(tmp_path, "div.toml", **{"[damping]": "[loading]\ngravity = [0.0, -1e300]\n\n[damping]",
                                           "force_drop = 0.2": "", "platen_travel = 0.002": "max_steps = 10000"})
    out = tmp_path / "out"
    r = cli("run", sc, "--out", out, "--quiet")
    assert r.returncode == 3, r.stderr
    assert "diverged" in r.stderr and "Traceback" not in r.stderr
    m = gl.Results(out).manifest
    assert m["status"] == "diverged" and m["error"]
    for f in out.rglob("*.json"):
        strict(f.read_text())
    assert len(gl.Results(out).series["step"]) >= 1


@pytest.mark.parametrize("command", ["compress", "reproduce"])
def test_compress_and_reproduce_exit_3_with_valid_outputs_when_the_engine_diverges(command, tmp_path, monkeypatch):
    # Their inputs (the paper's sample, a speed bounded by the radius per
    # step) cannot make the engine diverge: the engine's error is faked after
    # a few hundred steps, in process, to follow the path to exit 3.
    from typer.testing import CliRunner

    from grainlink.cli import app
    from grainlink.simulation import Simulation

    real, calls = Simulation.run, []

    def run(self, steps):
        calls.append(steps)
        if len(calls) > 5:
            raise gl.SimulationError("non-finite state at step 600 (t = 7.6e-4 s): grain id 12 has position = NaN (a fake)")
        return real(self, steps)

    monkeypatch.setattr(Simulation, "run", run)
    out = tmp_path / "out"
    args = ["compress", "--out", str(out), "--quiet"] if command == "compress" else \
        ["reproduce", "delenne2002", "--out", str(out), "--no-movies", "--no-checks", "--quiet"]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 3, (r.output, r.exception)
    assert "diverged" in r.output and "grain id 12" in r.output
    for f in out.rglob("*.json"):
        strict(f.read_text())


def test_gravity_of_1e20_diverges_where_the_engine_bounds_a_grains_step(tmp_path):
    # A finite blow-up: every grain falls faster than its radius per step
    # within a few steps; it used to exit 0 with 1e46 J of kinetic energy.
    sc = scenario(tmp_path, "div.toml", **{"[damping]": "[loading]\ngravity = [0.0, -1e20]\n\n[damping]",
                                           "force_drop = 0.2": "", "platen_travel = 0.002": "max_steps = 2000"})
    r = cli("run", sc, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 3, r.stderr
    assert gl.Results(tmp_path / "out").manifest["status"] == "diverged"


def test_an_energy_balance_beyond_its_bound_diverges_and_the_key_sets_the_bound(tmp_path):
    # A healthy compression closes its balance to about 1e-3 of the energy in
    # play (the engine's tests): a bound of 1e-9 (stop.max_energy_error) is
    # passed within the first checks, and the run stops as diverged, naming
    # the energy balance; with the default (0.5) the same run finishes.
    sc = scenario(tmp_path, "tight.toml", **{"platen_travel = 0.002": "platen_travel = 0.0001\nmax_energy_error = 1e-9"})
    r = cli("run", sc, "--out", tmp_path / "tight", "--quiet")
    assert r.returncode == 3 and "energy balance" in r.stderr, r.stderr
    m = gl.Results(tmp_path / "tight").manifest
    assert m["status"] == "diverged" and "max_energy_error = 1e-9 of the energy in play" in m["error"]
    sc = scenario(tmp_path, "default.toml", **{"platen_travel = 0.002": "platen_travel = 0.0001"})
    assert cli("run", sc, "--out", tmp_path / "default", "--quiet").returncode == 0


def test_json_files_never_hold_nan_or_infinity(tmp_path):
    import numpy as np

    p = write_json(tmp_path / "x.json", {"a": float("nan"), "b": [float("inf"), -math.inf, 1.5], "c": np.float32("nan"),
                                         "d": np.array([1.0, np.nan]), "e": (np.float64(2.0),)})
    assert strict(p.read_text()) == {"a": None, "b": [None, None, 1.5], "c": None, "d": [1.0, None], "e": [2.0]}
    r = cli("run", SETTLING, "--out", tmp_path / "run", "--quiet")
    assert r.returncode == 0
    for f in (tmp_path / "run").rglob("*.json"):
        strict(f.read_text())


@pytest.mark.parametrize("command", ["compress", "run"])
def test_progress_bars_redraw_at_most_ten_times_a_second(command, tmp_path):
    # compress redrew its bar on every point: 314 KB of output for a 0.2 s run.
    args = ["compress", "--out", str(tmp_path / "c")] if command == "compress" else ["run", str(small(tmp_path)), "--out", str(tmp_path / "r")]
    master, slave = pty.openpty()
    t0 = time.time()
    p = subprocess.Popen([sys.executable, "-m", "grainlink.cli", *args], stdout=subprocess.DEVNULL, stderr=slave, close_fds=True)
    os.close(slave)
    data = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        data += chunk
    p.wait()
    wall = time.time() - t0
    assert p.returncode == 0
    redraws = data.count(b"\r")
    assert 0 < redraws <= 12 * wall + 5, (redraws, wall, len(data))
