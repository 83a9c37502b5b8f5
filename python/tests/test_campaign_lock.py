"""An output folder never holds two runs: two `grainlink campaign` processes
on the same --out do not both run (grainlink.outlock). The second exits 2
naming the first's pid; a lock left by a campaign that died is stale and
taken over. Real processes, the paper's 33-disc sample."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grainlink._core import InputError
from grainlink.outlock import NAME, FolderLock

ROOT = Path(__file__).resolve().parents[2]
INTACT = (ROOT / "examples" / "delenne2002_intact.toml").read_text()


def campaign_files(folder: Path, steps: int, replicates: int) -> Path:
    """The intact sample stopped after ``steps`` steps, ``replicates`` seeds of it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(INTACT.replace("[stop]\n", f"[stop]\nmax_steps = {steps}\n"))
    spec = folder / "c.toml"
    spec.write_text(f'[campaign]\nname = "lock"\nbase = "base.toml"\nreplicates = {replicates}\n')
    return spec


def campaign(spec: Path, out: Path, quiet: bool = True):
    return subprocess.Popen([sys.executable, "-m", "grainlink.cli", "campaign", str(spec), "--out", str(out), "--workers", "1",
                             *(["--quiet"] if quiet else [])], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_second_campaign_on_the_same_folder_exits_2_while_the_first_runs(tmp_path):
    # The first campaign (10 runs of 30 000 steps on one worker, several
    # seconds) holds the lock from before its cluster starts; the second,
    # started once the first's runs/ folder exists, is refused naming the
    # first's pid and writes nothing; the first ends ok and removes the lock.
    spec = campaign_files(tmp_path, steps=30000, replicates=10)
    out = tmp_path / "out"
    first = campaign(spec, out)
    deadline = time.monotonic() + 120
    while not (out / "runs").is_dir() and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (out / NAME).is_file() and first.poll() is None, first.stderr.read() if first.poll() is not None else ""
    held = json.loads((out / NAME).read_text())
    assert held["pid"] == first.pid
    second = campaign(spec, out)
    _, err = second.communicate(timeout=120)
    still_running = first.poll() is None
    assert second.returncode == 2, err
    assert f"in use by another grainlink campaign (process {first.pid}" in err, err
    assert still_running, "the first campaign was still running when the second was refused"
    first.communicate(timeout=240)
    assert first.returncode == 0
    assert not (out / NAME).exists(), "the lock is removed at the end"
    table = json.loads((out / "campaign.json").read_text())
    assert len(table["runs"]) == 10


def test_a_lock_left_by_a_killed_campaign_is_stale_and_taken_over(tmp_path):
    # A process holds the lock and is killed (SIGKILL: it cannot remove the
    # file); its pid is dead, its flock gone: the next campaign says it takes
    # the stale lock over, runs, and leaves no lock.
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom grainlink.outlock import FolderLock\n"
                               f"FolderLock({str(out)!r}).acquire()\nprint('held', flush=True)\ntime.sleep(600)\n"],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=30)
    assert json.loads((out / NAME).read_text())["pid"] == holder.pid
    p = campaign(campaign_files(tmp_path, steps=1500, replicates=1), out, quiet=False)  # --quiet drops the notice
    text, err = p.communicate(timeout=240)
    assert p.returncode == 0, err
    assert f"stale lock of a campaign that ended without releasing it (process {holder.pid}" in text + err
    assert not (out / NAME).exists()


def test_a_held_lock_refuses_and_a_refusal_leaves_no_folder(tmp_path):
    # In one process: a second lock on a held folder is refused (InputError,
    # what `grainlink campaign` exits 2 with); released, it can be taken; a
    # lock of a folder that did not exist leaves nothing once released.
    out = tmp_path / "new"
    with FolderLock(out):
        with pytest.raises(InputError, match=r"is in use by another grainlink campaign \(process \d+"):
            FolderLock(out).acquire()
    assert not out.exists()
    with FolderLock(out) as lock:
        assert lock.stale is None and (out / NAME).is_file()
