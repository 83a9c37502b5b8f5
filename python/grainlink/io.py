"""Writing results atomically: a temporary file in the same folder, then a
rename, so a run killed at any moment never leaves a half-written file."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import signal
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Holds Ctrl-C (SIGINT) back until the block ends, then raises
    KeyboardInterrupt: a write is never cut between its temporary file and
    its rename. Only in the main thread (where Python handles signals), and
    only while Ctrl-C raises KeyboardInterrupt: a process that ignores SIGINT
    (a job started in the background by a shell inherits SIG_IGN) keeps
    ignoring it during writes too."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; on success it is renamed to
    ``path`` (with the usual permissions), on failure removed. Ctrl-C waits
    for the write to end."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _interrupts_deferred():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + path.suffix)
        os.close(fd)
        try:
            yield Path(tmp)
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Writes ``data`` to ``path`` through a temporary file and a rename."""
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def finite_json(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, ±Infinity, numpy's too)
    replaced by None, so that it is strict JSON: a value that could not be
    computed (a stiffness fitted on too few points, a diverged energy) is
    written ``null``."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_json(v) for v in obj]
    if type(obj).__module__ == "numpy":
        if hasattr(obj, "tolist"):
            return finite_json(obj.tolist())
    return obj


def json_text(obj: Any, indent: int = 2) -> str:
    """Strict JSON (no NaN or Infinity: they become null, see finite_json)."""
    return json.dumps(finite_json(obj), indent=indent, sort_keys=False, allow_nan=False)


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Writes ``obj`` as strict JSON: non-finite floats become null."""
    return atomic_write_text(path, json_text(obj) + "\n")


def write_csv(path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]], prefix: Sequence[str] = ()) -> Path:
    """A CSV with a header line; floats written with full precision (repr).
    ``prefix``: lines (without their newline) written as they are after the
    header, before ``rows`` (a restart's history, kept to the byte)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for line in prefix:
        buf.write(line + "\n")
    for row in rows:
        w.writerow([repr(float(x)) if isinstance(x, float) else x for x in row])
    return atomic_write_text(path, buf.getvalue())


#: The names atomic_target gives its temporaries: ``.NAME.XXXXXXXX.tmpSUFFIX``.
TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp(\.[^.]+)?$")


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Removes the temporaries of atomic_target that a killed process left in
    ``folder`` and its subfolders (a SIGKILL between a temporary's creation
    and its rename). Only for a folder no other grainlink process writes into."""
    removed: list[Path] = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for root, _, files in os.walk(folder):
        for name in files:
            if TEMPORARY.match(name):
                p = Path(root) / name
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
                    removed.append(p)
    return removed


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 130) -> Path:
    """Saves a matplotlib figure atomically as PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return atomic_write_bytes(path, buf.getvalue())
