"""Files we write: atomically (temporary file, fsync, rename), with the user's umask, checked before work."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from piecewise_adaptive.errors import ConfigError


def check_writable(path: str | Path, what: str) -> Path:
    """``path`` as a Path if a file can be written there, else ConfigError saying why (nothing is written)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(what, str(path), "a file name, not a folder")
    parent = path.parent
    if not parent.is_dir():
        raise ConfigError(what, str(path), f"a file in an existing folder ({parent} does not exist)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(what, str(path), f"a file in a folder you can write to ({parent} is not writable)")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(what, str(path), "a file you may overwrite (it is read-only)")
    return path


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells it (os.umask would set it)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None], what: str) -> Path:
    """Write ``path`` through ``write(handle)`` so that readers see the old file or the new one, never part.

    The data goes to a temporary file in the same folder, is flushed and fsync'ed, gets the permissions a
    new file would get under the user's umask, and replaces ``path`` by one rename; a failure at any
    point (an exception, a full disk, a kill) leaves the previous file untouched.
    """
    path = check_writable(path, what)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)  # make the rename itself durable
    finally:
        os.close(dir_fd)
    return path


def atomic_write_bytes(path: str | Path, data: bytes, what: str) -> Path:
    """``atomic_write`` of bytes already in memory."""

    def write(handle: IO[bytes]) -> None:
        handle.write(data)

    return atomic_write(path, write, what)
