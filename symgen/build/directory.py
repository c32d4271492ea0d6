"""The cache directory: where it is and how files are written into it."""
from __future__ import annotations

import os
import tempfile
import threading
import warnings
from pathlib import Path


def cache_root() -> Path:
    """$SYMGEN_CACHE_DIR, else ~/.cache/symgen; a read-only location falls back to a
    temporary directory with a warning."""
    root = Path(os.environ.get("SYMGEN_CACHE_DIR") or Path.home() / ".cache" / "symgen")
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=root, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
        return root
    except OSError as e:
        fallback = Path(tempfile.gettempdir()) / f"symgen-cache-{os.getuid()}"
        fallback.mkdir(parents=True, exist_ok=True)
        warnings.warn(f"symgen cache {root} is not writable ({e.strerror}); using {fallback}",
                      RuntimeWarning, stacklevel=3)
        return fallback


def _tmp_path(path: Path) -> Path:
    """A temporary name beside path, private to this process and thread (two
    threads probing or storing at once must not share one)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")


def _write_atomic(path: Path, text: str):
    tmp = _tmp_path(path)
    tmp.write_text(text)
    os.replace(tmp, path)
