"""Reading the user's input files (scenarios, materials, CSV tables):
a folder, a missing file or bytes that are not UTF-8 are refused with a
message naming the file, never a traceback."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from grainlink._core import InputError


def read_text(path: Path, what: str) -> str:
    """A text file's content, refusing a folder, a missing file and bytes
    that are not UTF-8 with a message naming the file."""
    if path.is_dir():
        raise InputError(f"invalid {what}: {path} is a folder, expected a file")
    if not path.is_file():
        raise InputError(f"invalid {what}: file {path} does not exist")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"invalid {what}: {path} cannot be read ({e.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"invalid {what}: {path} is not UTF-8 text (byte {e.start}: {data[e.start:e.start + 1]!r})") from None


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """A TOML file's tables (``read_text``'s checks, then the parse), a
    syntax error refused naming the file, its line and column."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"invalid {what} {path}: {e}") from None
