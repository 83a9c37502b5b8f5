"""The wheel (issue 22): built by `maturin build --release` (the README's
"Install from a wheel"), installed into a fresh virtual environment with no
Rust toolchain on PATH, it runs as the checkout's build does.

The wheel is built once per session into a temporary folder, in the
checkout's cargo target folder (CARGO_TARGET_DIR, else `target/`), so that
after the README's `pip install .` it only packs what cargo already built
(a few seconds; about two minutes from a cold release build). Its dependencies
are installed with `-c requirements.lock`, from the package registry or pip's
cache. The sdist (`maturin sdist`) is checked for what a build from it needs."""

import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VERSION = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]
# The short test of the paper's sample: 20 µm of platen travel, before any rupture.
TRAVEL_M = 2e-5


def _maturin() -> str:
    """The maturin the test extra installs (pinned in requirements.lock)."""
    beside = Path(sys.executable).parent / "maturin"
    found = str(beside) if beside.exists() else shutil.which("maturin")
    assert found, "maturin is not installed: pip install -c requirements.lock '.[test]'"
    return found


def _build_env() -> dict:
    env = dict(os.environ)
    env.setdefault("CARGO_TARGET_DIR", str(ROOT / "target"))
    return env


def _without_rust() -> dict:
    """The environment with every folder holding cargo or rustc taken off
    PATH, and the toolchain's own variables dropped."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP", "RUSTC", "VIRTUAL_ENV", "PYTHON"))}
    keep = [d for d in env.get("PATH", "").split(os.pathsep)
            if d and not any((Path(d) / tool).exists() for tool in ("cargo", "rustc", "rustup"))]
    env["PATH"] = os.pathsep.join(keep)
    return env


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    for command in (["build", "--release"], ["sdist"]):
        r = subprocess.run([_maturin(), *command, "--out", str(out), *(["--interpreter", sys.executable] if command[0] == "build" else [])], cwd=ROOT, env=_build_env(),
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def wheel(dist) -> Path:
    (found,) = dist.glob("*.whl")
    return found


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> tuple[Path, dict]:
    """A fresh virtual environment (no system site packages) holding the
    wheel and its dependencies, and the Rust-free environment to run it in."""
    root = tmp_path_factory.mktemp("venv")
    env = _without_rust()
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(root)], check=True, env=env, timeout=300)
    env["PATH"] = os.pathsep.join([str(root / "bin"), env["PATH"]])
    r = subprocess.run([str(root / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                        "-c", str(ROOT / "requirements.lock"), str(wheel)],
                       env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return root, env


def run(venv, *args, cwd):
    root, env = venv
    return subprocess.run([str(root / "bin" / args[0]), *map(str, args[1:])], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_the_wheel_is_named_for_every_python_from_311_on_and_this_platform(wheel):
    # abi3: one wheel for CPython >= 3.11 (pyo3's abi3-py311); the manylinux
    # tag maturin found from the glibc symbols the library uses.
    machine = platform.machine()
    assert re.fullmatch(rf"grainlink-{re.escape(VERSION)}-cp311-abi3-(manylinux_2_\d+|linux)_{machine}\.whl", wheel.name), wheel.name


def test_the_wheel_holds_the_package_and_nothing_else(wheel):
    with zipfile.ZipFile(wheel) as z:
        infos = z.infolist()
        metadata = z.read(f"grainlink-{VERSION}.dist-info/METADATA").decode()
    names = [i.filename for i in infos]
    dist_info = f"grainlink-{VERSION}.dist-info/"
    package = sorted(n for n in names if not n.startswith(dist_info))
    # Exactly the checkout's modules, the engine's type stub and the PEP 561
    # marker (py.typed), and the compiled engine: no tests, no data, no
    # figures, no caches, no build leftovers.
    source = ROOT / "python" / "grainlink"
    modules = sorted(f"grainlink/{p.name}" for p in [*source.glob("*.py"), *source.glob("*.pyi"), source / "py.typed"])
    assert {"grainlink/_core.pyi", "grainlink/py.typed"} <= set(modules)
    libraries = [n for n in package if n.endswith(".so")]
    assert libraries == ["grainlink/_core.abi3.so"], libraries
    assert sorted(set(package) - set(libraries)) == modules
    for part in ("tests/", "target/", ".venv", "__pycache__", ".pyc", "docs/", ".png", ".csv", ".toml", "examples/"):
        assert not [n for n in names if part in n], part
    # Size: the stripped engine is about 2.5 MB (15 MB with the release
    # profile's debug line tables, which `strip = true` drops); the bound
    # leaves room for growth but fails on debug info or stray data.
    size = {i.filename: i.file_size for i in infos}
    assert size["grainlink/_core.abi3.so"] < 8e6, size["grainlink/_core.abi3.so"]
    assert wheel.stat().st_size < 5e6, wheel.stat().st_size
    # The metadata users and indexes read: version, dependencies, links, classifiers.
    assert f"\nVersion: {VERSION}\n" in metadata and "\nRequires-Python: >=3.11\n" in metadata
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    for dep in project["dependencies"]:
        name = re.match(r"[A-Za-z0-9_.-]+", dep).group()
        assert re.search(rf"^Requires-Dist: {re.escape(name)}\b", metadata, flags=re.M | re.I), dep
    assert metadata.count("\nProject-URL: ") >= 4 and metadata.count("\nClassifier: ") >= 8 and "\nKeywords: " in metadata


def test_the_sdist_holds_what_a_build_needs_and_no_leftovers(dist):
    (sdist,) = dist.glob("*.tar.gz")
    assert sdist.name == f"grainlink-{VERSION}.tar.gz"
    with tarfile.open(sdist) as t:
        names = [n.split("/", 1)[1] for n in t.getnames() if "/" in n]
    for needed in ("pyproject.toml", "Cargo.toml", "Cargo.lock", "README.md", "LICENSE", "crates/grainlink/Cargo.toml",
                   "crates/grainlink/src/lib.rs", "python/Cargo.toml", "python/src/lib.rs", "python/grainlink/__init__.py"):
        assert needed in names, needed
    for part in ("target/", ".venv", "__pycache__", ".so", "results/"):
        assert not [n for n in names if part in n], part


def test_the_installed_wheel_runs_without_a_rust_toolchain(venv, tmp_path):
    root, _ = venv
    r = run(venv, "python", "-c", "import shutil, grainlink; print(shutil.which('cargo'), shutil.which('rustc'), grainlink.__file__)",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    cargo, rustc, location = r.stdout.split()
    assert cargo == rustc == "None"
    # The package imported is the wheel's, in the fresh environment, not the checkout's.
    assert Path(location).is_relative_to(root), location
    for command in (["grainlink", "--version"], ["python", "-m", "grainlink", "--version"]):
        r = run(venv, *command, cwd=tmp_path)
        assert r.returncode == 0 and r.stdout == f"grainlink {VERSION}\n", (command, r.stdout, r.stderr)


def test_the_wheel_compresses_the_papers_sample_as_the_checkouts_build_does(venv, tmp_path):
    # Same source, same release profile: the wheel's engine gives the same
    # bits as the one the checkout built (stiffness, force, steps compared exactly).
    from grainlink.compression import CompressionSettings, compress

    r = run(venv, "grainlink", "compress", "--out", tmp_path / "wheel", "--max-displacement", TRAVEL_M, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert {p.name for p in (tmp_path / "wheel").iterdir()} == {"curve.csv", "summary.json", "curve.png"}
    got = json.loads((tmp_path / "wheel" / "summary.json").read_text())
    assert got["grainlink_version"] == VERSION and got["status"] == "finished" and got["stopped_by"] == "displacement limit"
    here = compress(settings=CompressionSettings(max_displacement=TRAVEL_M)).summary
    for key in ("stiffness_N_per_m", "peak_force_N", "steps", "final_displacement_m", "broken_bonds"):
        assert got[key] == here[key], key
    # `python -m grainlink` is the same command: same options, same result.
    r = run(venv, "python", "-m", "grainlink", "compress", "--out", tmp_path / "m", "--max-displacement", TRAVEL_M, "--quiet",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "m" / "summary.json").read_text())["peak_force_N"] == got["peak_force_N"]
