"""Atomic file output: a half-written file never appears under the final name.

The writer produces the content in a temporary file created in the *same directory*
as the destination (so that the final ``os.replace`` is a rename within one file
system, which is atomic on POSIX and Windows).  If the writer raises, the temporary
file is removed and the exception propagates; an existing file at ``path`` is then
left untouched.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from typing import Any

__all__ = ["atomic_write"]


def atomic_write(
    path: str | os.PathLike,
    writer: Callable[[Any], Any],
    *,
    pass_file: bool = False,
    text: bool = False,
    encoding: str = "utf-8",
) -> str:
    """Write ``path`` atomically; return the final path as a string.

    ``writer(tmp)`` produces the content.  By default it receives the temporary file's
    path (a ``str``; it may open, write and close it itself, e.g. ``img.save(tmp,
    format="PNG")`` or ``fig.savefig(tmp, format="png")`` -- pass the format
    explicitly because the temporary name does not end in the destination's suffix).
    With ``pass_file=True`` it receives an open file object instead (binary, or text
    with ``text=True``), which is flushed, fsynced and closed here.

    The parent directory must exist (``FileNotFoundError`` otherwise).  The result
    gets the mode of the file it replaces, or 0o644 for a new file (``mkstemp``
    would otherwise leave it at 0o600).
    """
    final = os.fspath(path)
    if isinstance(final, bytes):
        final = os.fsdecode(final)
    if not final:
        raise ValueError("atomic_write: empty path")
    directory = os.path.dirname(os.path.abspath(final))
    if not os.path.isdir(directory):
        raise FileNotFoundError(f"atomic_write: directory {directory!r} does not exist (for {final!r})")
    if os.path.isdir(final):
        raise IsADirectoryError(f"atomic_write: {final!r} is a directory")

    base = os.path.basename(final)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=".tmp", dir=directory)
    try:
        if pass_file:
            mode = "w" if text else "wb"
            kwargs = {"encoding": encoding} if text else {}
            with os.fdopen(fd, mode, **kwargs) as fh:
                fd = -1
                writer(fh)
                fh.flush()
                os.fsync(fh.fileno())
        else:
            os.close(fd)
            fd = -1
            writer(tmp)
            if not os.path.exists(tmp):
                raise RuntimeError(f"atomic_write: the writer removed or did not create {tmp!r}")
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        try:
            mode_bits = os.stat(final).st_mode & 0o7777
        except FileNotFoundError:
            mode_bits = 0o644
        os.chmod(tmp, mode_bits)
        os.replace(tmp, final)
    except BaseException:
        if fd >= 0:
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return final
