"""Writing files safely: the one atomic write of towjax, and JSON without NaN.

Standard library only (the ``towjax`` command imports it without JAX, pandas or pyarrow).
``atomic_write`` is used for every file towjax writes: the sweep results directory
(``towjax.sweep.store``), the tuner's outputs and the command line's parquet, PNG and JSON files.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux: /proc), since
    ``os.umask`` can only be read by setting it, which races with other threads creating files."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_dir(directory: Path) -> None:
    """Flush a directory's entries (the rename) to disk; skipped where directories cannot be opened."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def output_problem(path: str | os.PathLike[str], *, directory: bool = False) -> str | None:
    """Why ``path`` cannot be written (None when it can), checked before any work starts: a
    file path must not be a directory, a results ``directory`` must not be a file, and the
    nearest existing folder above must be writable (``atomic_write`` creates the missing ones)."""
    p = Path(path)
    if not directory and p.is_dir():
        return f"output path {str(p)!r} is a directory"
    if directory and p.exists() and not p.is_dir():
        return f"output path {str(p)!r} exists and is not a directory"
    parent = p if directory and p.is_dir() else p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"cannot create {str(p)!r}: {str(parent)!r} is not a directory"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot write {str(p)!r}: the folder {str(parent)!r} is not writable"
    # the permission bits do not tell everything (a read-only or virtual file system, or root's
    # access): make and remove an empty folder where the first missing one would go
    import tempfile

    try:
        os.rmdir(tempfile.mkdtemp(prefix=".towjax-probe-", dir=parent))
    except OSError as exc:
        return f"cannot write {str(p)!r}: cannot create anything in {str(parent)!r} ({exc.strerror or exc})"
    return None


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], None]) -> None:
    """Write ``path`` all at once or not at all.

    ``write(tmp)`` writes the content to a hidden temporary file beside ``path`` (same
    directory, so the rename cannot cross file systems; the directory is created if needed).
    The file is then flushed to disk (fsync), given the mode a new file gets under the umask
    (``0o666 & ~umask``, not mkstemp's 0600), renamed onto ``path`` and the directory is
    flushed too. On any failure the temporary file is removed and a previous ``path`` is left
    as it was, so a file under its final name is always complete.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def write_bytes(data: bytes) -> Callable[[str], None]:
    """A ``write`` for ``atomic_write`` that writes ``data``."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    return write


def write_text(text: str) -> Callable[[str], None]:
    """A ``write`` for ``atomic_write`` that writes ``text`` as UTF-8."""

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return write


def json_safe(x: Any) -> Any:
    """NaN and infinities -> None (strict JSON has no NaN), recursively through dicts, lists and
    tuples (``float`` and its subclasses, such as ``numpy.float64``)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_safe(v) for v in x]
    return x


__all__ = ["atomic_write", "json_safe", "write_bytes", "write_text"]
