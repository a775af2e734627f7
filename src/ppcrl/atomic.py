"""Atomic file writes: a temporary file in the same folder, fsynced, then ``os.replace``.

A reader (or a resumed campaign) sees either the complete file or none, whenever the
writing process dies. Temporaries are named ``.<name>.<random>.tmp``.
"""

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any


def temporary_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")


def write_with(path: Path, write: Callable[[Path], Any]) -> None:
    """Call ``write(tmp)`` to fill a temporary file, fsync it and move it onto ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    write_with(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))
