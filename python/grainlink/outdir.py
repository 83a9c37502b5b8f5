"""The output folder of a command (``--out``), the same rules for every
command that writes one (run, compress, doublet, envelope, calibrate,
reproduce):

- a folder that does not exist, or an empty one, is written into directly
  (``run`` writes it as it goes, so a killed run leaves valid files);
- a folder that holds files is refused (:class:`InputError`, exit code 2)
  unless ``overwrite``: then the new outputs are written into a hidden
  sibling ``.NAME.new-PID`` and swapped in at the end as a whole (an atomic
  exchange where the system has one), the old folder removed after; a
  failed or killed command leaves the old folder as it was;
- ``own``: the folder is the command's own (a restart in place): written
  into directly although it holds files;
- a path that is a file, lies under a file, or cannot be written is refused
  up front; a refusal writes nothing, not even an empty folder.

``check()`` refuses, ``open()`` makes the folder to write into, ``commit()``
swaps it in, ``discard()`` drops a sibling."""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shutil
from pathlib import Path
from typing import Iterable, Iterator

from grainlink._core import InputError, SimulationError
from grainlink.io import TEMPORARY, _interrupts_deferred, remove_stale_temporaries

_SIBLING = re.compile(r"^\.(?P<name>.+)\.(?P<kind>new|old)-(?P<pid>\d+)$")


def _writable(p: Path) -> bool:
    return os.access(p, os.W_OK | os.X_OK)


def _inside(child: Path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(child)).relative_to(os.path.realpath(folder))
        return True
    except ValueError:
        return False


def process_alive(pid: int) -> bool:
    """Whether a process of this id runs on this machine (this one's own: yes)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _exchange(a: Path, b: Path) -> bool:
    """Swaps two paths atomically (Linux renameat2 RENAME_EXCHANGE); False
    where the system lacks it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    r = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return bool(r == 0)


class OutputFolder:
    """``--out`` of a command; see the module's docstring."""

    def __init__(self, path: str | os.PathLike[str], overwrite: bool = False, own: bool = False,
                 inputs: Iterable[str | os.PathLike[str] | None] = ()) -> None:
        self.path = Path(os.path.abspath(path))
        self.shown = Path(path)
        self.overwrite = overwrite
        self.own = own
        self.inputs = [Path(p) for p in inputs if p]
        self.sibling: Path | None = None
        self._replace = False

    def _refuse(self, why: str) -> None:
        raise InputError(f"invalid --out: {why}")

    def _entries(self) -> list[str]:
        return sorted(e for e in os.listdir(self.path) if not TEMPORARY.match(e))

    def check(self) -> "OutputFolder":
        """Refuses (InputError) a path that cannot be the command's output
        folder; writes nothing."""
        p, shown = self.path, self.shown
        if p.exists() and not p.is_dir():
            self._refuse(f"{shown} is a file, expected a folder (or a path to make one)")
        anc = p
        while not anc.exists():
            anc = anc.parent
        if not anc.is_dir():
            self._refuse(f"{shown} lies under {anc}, which is a file, so the folder cannot be made")
        if anc != p:
            if not _writable(anc):
                self._refuse(f"{shown} cannot be made: folder {anc} is not writable")
            return self
        if not _writable(p):
            self._refuse(f"folder {shown} is not writable")
        entries = self._entries()
        if not entries:
            return self
        if not self.overwrite:
            if self.own:
                return self
            listed = ", ".join(entries[:4]) + (", …" if len(entries) > 4 else "")
            self._refuse(f"folder {shown} already holds files ({listed}); pass --overwrite to replace it "
                         f"as a whole, or choose another folder")
        if p.parent == p:
            self._refuse(f"{shown} is the root folder, which --overwrite cannot replace")
        if not _writable(p.parent):
            self._refuse(f"--overwrite writes beside {shown} then swaps it in, but folder {p.parent} is not writable")
        if _inside(Path.cwd(), p):
            self._refuse(f"--overwrite would replace {shown}, which holds the current folder")
        for f in self.inputs:
            if _inside(f, p) and os.path.realpath(f) != os.path.realpath(p):
                self._refuse(f"--overwrite would replace {shown}, which holds the input {f}")
        self._replace = True
        return self

    def open(self) -> Path:
        """Makes the folder to write into and returns it: the folder itself,
        or with --overwrite a hidden sibling. Removes our temporaries (and
        siblings) that killed processes left."""
        if self._replace:
            self._clean_siblings()
            self.sibling = self.path.parent / f".{self.path.name}.new-{os.getpid()}"
            if self.sibling.exists():
                shutil.rmtree(self.sibling)
            self.sibling.mkdir()
            return self.sibling
        self.path.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(self.path)
        return self.path

    def commit(self) -> Path:
        """Swaps the sibling in (the old folder removed after); nothing to do
        for a folder written directly. Ctrl-C waits for the swap."""
        if self.sibling is None or not self.sibling.exists():
            return self.path
        with _interrupts_deferred():
            if self.path.exists() and _exchange(self.sibling, self.path):
                shutil.rmtree(self.sibling, ignore_errors=True)
            else:
                old = self.path.parent / f".{self.path.name}.old-{os.getpid()}"
                if self.path.exists():
                    os.rename(self.path, old)
                os.rename(self.sibling, self.path)
                shutil.rmtree(old, ignore_errors=True)
        self.sibling = None
        return self.path

    def discard(self) -> None:
        """Drops the sibling of a command that failed: the old folder stays."""
        if self.sibling is not None:
            shutil.rmtree(self.sibling, ignore_errors=True)
            self.sibling = None

    def _clean_siblings(self) -> None:
        """Siblings of this folder left by killed processes (their pid no
        longer runs): a ``.old`` one with the folder missing (killed between
        the two renames where there is no atomic exchange) is put back,
        any other removed."""
        parent = self.path.parent
        for e in os.listdir(parent):
            m = _SIBLING.match(e)
            if not m or m["name"] != self.path.name or process_alive(int(m["pid"])):
                continue
            p = parent / e
            if m["kind"] == "old" and not self.path.exists():
                os.rename(p, self.path)
            else:
                shutil.rmtree(p, ignore_errors=True)

    @contextlib.contextmanager
    def writing(self) -> Iterator[Path]:
        """``with folder.writing() as d:`` write into ``d``; swapped in when
        the block ends or raises SimulationError (the outputs up to a
        divergence), dropped if it raises anything else."""
        d = self.open()
        try:
            yield d
        except SimulationError:
            self.commit()  # a divergence: what was written so far is valid, and says so
            raise
        except BaseException:
            self.discard()
            raise
        self.commit()


def output_folder(path: str | os.PathLike[str], overwrite: bool = False, own: bool = False,
                  inputs: Iterable[str | os.PathLike[str] | None] = ()) -> OutputFolder:
    """An :class:`OutputFolder`, checked (InputError if refused)."""
    return OutputFolder(path, overwrite=overwrite, own=own, inputs=inputs).check()
