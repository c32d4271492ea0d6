"""Reading untrusted files safely and writing output files atomically.

Reading (``read_limited``, ``confined``): only regular files are read (a FIFO,
device or directory is refused without blocking), at most ``limit + 1`` bytes
whatever ``st_size`` says, and every path that cannot be read gets the same
message, so an error does not tell whether a path exists. Paths named inside a
file (a scene's sky image) resolve against that file's folder and must stay in
it unless the caller opts in.

Writing (``atomic_write``): the content goes to a temporary file in the
destination's directory, then ``os.replace`` puts it under the final name (atomic
on POSIX and Windows), so a half-written file never appears. Only a regular file
(or nothing) is replaced; a FIFO (a pipe, standard output) is written through; a
device, socket or directory is refused.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from symgen.errors import InputError

__all__ = ["atomic_write", "confined", "read_limited"]


# --- reading -------------------------------------------------------------------------------
def _unreadable(what: str, path) -> InputError:
    return InputError(f"cannot read {what} {os.fspath(path)!r}: it does not exist or is not a readable regular file")


_CHUNK = 1 << 16


def read_limited(path: str | os.PathLike, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file at path, refused (InputError) if it holds more
    than limit bytes. Opens without blocking (a FIFO is refused, not waited on) and
    stops reading once past limit (at most one 64 KiB chunk more): st_size is not
    trusted (/proc files say 0)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except (OSError, ValueError, TypeError):
        raise _unreadable(what, path) from None
    try:
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise _unreadable(what, path)
            chunks, n = [], 0
            while n <= limit:  # whole chunks: some /proc files refuse reads of odd sizes
                b = os.read(fd, _CHUNK)
                if not b:
                    break
                chunks.append(b)
                n += len(b)
        except OSError:
            raise _unreadable(what, path) from None
        if n > limit:
            raise InputError(f"{what} {os.fspath(path)!r} is larger than {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def confined(name, folder: str | os.PathLike, allow_outside: bool, what: str) -> Path:
    """The path that `name` (given inside a file in `folder`) refers to: relative to
    folder, and (symbolic links resolved) inside it unless allow_outside. Returned
    as folder/name, unresolved, so that messages show the name as written."""
    if not isinstance(name, (str, os.PathLike)):
        raise InputError(f"{what} must be a path (a string), got {type(name).__name__}")
    joined = Path(folder) / os.fspath(name)
    base = Path(os.path.realpath(folder))
    if not allow_outside and not Path(os.path.realpath(joined)).is_relative_to(base):
        raise InputError(
            f"{what} {os.fspath(name)!r} is outside the scene file's folder {base}; "
            "to read it anyway pass allow_outside=True (command line: --allow-outside-paths)"
        )
    return joined


# --- writing -------------------------------------------------------------------------------
_KINDS = [
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a directory"),
]


def _kind(mode) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _through_fifo(final: str, writer, pass_file: bool, text: bool, encoding: str):
    """Write the content into a FIFO (a reader is waiting for it): produced in a
    private temporary file first, since writers expect a seekable file."""
    with tempfile.TemporaryDirectory(prefix="symgen-out-") as d:
        tmp = os.path.join(d, "out")
        if pass_file:
            with open(tmp, "w" if text else "wb", **({"encoding": encoding} if text else {})) as fh:
                writer(fh)
        else:
            writer(tmp)
        with open(tmp, "rb") as src, open(final, "wb") as dst:
            shutil.copyfileobj(src, dst)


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

    The parent directory must exist (``FileNotFoundError`` otherwise).  A symbolic
    link is followed (its target is replaced, the link kept).  An existing FIFO is
    written through; a directory, device or socket is refused (``InputError``;
    ``IsADirectoryError`` for a directory) and left as it is.  The result gets the
    mode of the file it replaces, or 0o644 for a new file.
    """
    final = os.fspath(path)
    if isinstance(final, bytes):
        final = os.fsdecode(final)
    if not final:
        raise ValueError("atomic_write: empty path")
    try:
        st = os.stat(final)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise InputError(f"cannot write {final!r}: {e.strerror}") from None
    if st is not None and stat.S_ISFIFO(st.st_mode):
        _through_fifo(final, writer, pass_file, text, encoding)
        return final
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(f"atomic_write: {final!r} is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InputError(
            f"refusing to write {final!r}: it is {_kind(st.st_mode)}; symgen replaces only "
            "regular files (and writes through to a FIFO; on the command line '-o -' "
            "writes to standard output)"
        )
    target = os.path.realpath(final)  # a symlink's target is replaced, the link kept
    directory = os.path.dirname(target)
    if not os.path.isdir(directory):
        raise FileNotFoundError(
            f"atomic_write: directory {os.path.dirname(os.path.abspath(final))!r} does not exist (for {final!r})"
        )

    base = os.path.basename(target)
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
        mode_bits = stat.S_IMODE(st.st_mode) if st is not None else 0o644
        os.chmod(tmp, mode_bits)
        os.replace(tmp, target)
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
