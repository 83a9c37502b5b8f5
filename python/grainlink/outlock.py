"""The lock of a campaign's output folder: an output folder never holds two
runs, so two ``grainlink campaign`` processes on the same ``--out`` do not
both run; the second is refused (InputError, exit code 2).

``DIR/.campaign.lock`` holds the pid and host of the campaign that runs in
``DIR``, which holds an exclusive ``flock`` on it while it runs. The kernel
drops a process's flock when it dies, whatever kills it: a lock file left by
a dead campaign (SIGKILL, a crash) is stale, found so when its flock is free,
and taken over, its pid reported. The file is removed when the campaign
ends. Where flock is not available, the recorded pid decides: a lock of a
live process on this host refuses, a dead one's is stale."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path
from types import ModuleType
from typing import Any

from grainlink._core import InputError
from grainlink.outdir import process_alive

fcntl: ModuleType | None
try:
    import fcntl
except ImportError:  # not POSIX: the pid alone decides
    fcntl = None

NAME = ".campaign.lock"


def _read(fd: int) -> dict[str, Any]:
    os.lseek(fd, 0, os.SEEK_SET)
    try:
        data = json.loads(os.read(fd, 4096).decode("utf-8") or "{}")
    except (ValueError, UnicodeDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


class FolderLock:
    """``FolderLock(out).acquire()`` before a campaign writes into ``out``,
    ``release()`` when it ends (or ``with FolderLock(out):``). ``stale``:
    the record of a dead campaign's lock taken over, else None."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.path = self.folder / NAME
        self.fd: int | None = None
        self.stale: dict[str, Any] | None = None
        self.created = False

    def _refuse(self, holder: dict[str, Any]) -> None:
        pid, host = holder.get("pid"), holder.get("host")
        raise InputError(f"invalid --out: {self.folder} is in use by another grainlink campaign (process {pid} on "
                         f"{host}, lock file {self.path}); wait for it to end, or stop it, and run this one again "
                         "(it goes on from what that one finished)")

    def acquire(self) -> "FolderLock":
        self.created = not self.folder.exists()
        self.folder.mkdir(parents=True, exist_ok=True)
        me = {"pid": os.getpid(), "host": socket.gethostname()}
        for _ in range(10):  # the file may be removed by its holder between our open and our lock: open it again
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                if fcntl is not None:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    except BlockingIOError:
                        self._refuse(_read(fd))
                    if os.fstat(fd).st_ino != os.stat(self.path).st_ino:
                        raise FileNotFoundError(self.path)  # removed meanwhile: ours is an orphan inode
                old = _read(fd)
                pid = old.get("pid")
                if isinstance(pid, int) and pid != me["pid"]:
                    if fcntl is None and old.get("host") == me["host"] and process_alive(pid):
                        self._refuse(old)
                    self.stale = old  # its process is dead (its flock is free)
                os.ftruncate(fd, 0)
                os.lseek(fd, 0, os.SEEK_SET)
                os.write(fd, json.dumps(me).encode("utf-8"))
                os.fsync(fd)
            except FileNotFoundError:
                os.close(fd)
                continue
            except BaseException:
                os.close(fd)
                self._remove_created()
                raise
            self.fd = fd
            return self
        raise InputError(f"invalid --out: the lock file {self.path} keeps being removed by another process")

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            self.path.unlink()  # while still locked: a newcomer that opened it sees another inode and opens afresh
        except FileNotFoundError:
            pass
        os.close(self.fd)
        self.fd = None
        self._remove_created()

    def _remove_created(self) -> None:
        """The folder made for the lock, removed if nothing else was written
        in it (a campaign refused after the lock writes nothing)."""
        if self.created:
            try:
                self.folder.rmdir()
            except OSError:  # not empty: the campaign's files
                pass

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
