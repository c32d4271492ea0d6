"""Compiling generated C into a shared library, and the on-disk cache of
generated sources and libraries, keyed by a hash of everything that affects them.
Each stored library and source carries an HMAC under the cache's secret key
(symgen.build.directory), checked before the library is loaded or the source
compiled: a planted or altered entry is rebuilt, never used."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import logging
import os
import shutil
import time
from pathlib import Path

from symgen._version import __version__ as VERSION
from symgen.build.directory import (
    _tmp_path,
    _write_atomic,
    cache_root,
    load_record,
    make_private_dir,
    read_trusted,
    sign,
    store_record,
    verify,
)
from symgen.build.probe import base_flags, compiler, simd_width, template_sources, templates_dir
from symgen.errors import BuildError

log = logging.getLogger("symgen")
LIBNAME = "libsgkernel.so"


def _keyed(*parts: str) -> str:
    """sha256 of symgen's version, the toolchain (compiler, version, flags, SIMD
    width), the given parts and the C templates."""
    cc, ver = compiler()
    h = hashlib.sha256()
    for part in (VERSION, cc, ver, " ".join(base_flags()), str(simd_width()), *parts):
        h.update(part.encode())
        h.update(b"\0")
    for name, text in template_sources().items():
        h.update(name.encode() + b"\0" + text.encode() + b"\0")
    return h.hexdigest()


def cache_key(source: str, defines: tuple) -> str:
    return _keyed(" ".join(defines), source)[:24]


def build_context() -> str:
    """What every library's key holds besides its source and defines (see _keyed)."""
    return _keyed()


def source_key(ham, parts, mode, events) -> str:
    """Hash of everything the generated source depends on: the expressions (and
    split), the variables and parameters by role (q[i], p[i], par[k]), the parts,
    the mode, the events and the code generator's own files."""
    import sympy as sp  # here, not at import: a process whose kernels are cached never needs it

    from symgen.codegen.fingerprint import expression_digest, generator_options, role_names

    names = role_names(ham)
    digest = lambda e: expression_digest(e, names) if isinstance(e, sp.Basic) else repr(e)
    h = hashlib.sha256()
    items = [
        VERSION,
        mode,
        repr(tuple(parts)),
        digest(ham.expr),
        f"{len(ham.q)} {len(ham.params)}",
        "split " + " ".join(digest(e) for e in ham.split) if ham.split is not None else "",
        # (g, mask) pairs: a mask changes the code, and so the key
        repr(
            [
                tuple(None if x is None else digest(x) for x in (e if isinstance(e, tuple) else (e, None)))
                for e in events
            ]
        ),
        generator_options(),
        repr([sp.srepr(g) for g in getattr(ham, "positive", ())]),  # the domain check's step functions
    ]
    items += [text for _, text in generator_sources()]
    for it in items:
        h.update(it.encode() + b"\0")
    return h.hexdigest()[:24]


def generator_sources() -> list[tuple[str, str]]:
    """(name, text) of every file the generated source depends on: the model and
    codegen subpackages and the outcome list, so that any change there regenerates."""
    pkg = Path(__file__).resolve().parent.parent
    files = sorted([*(pkg / "model").glob("*.py"), *(pkg / "codegen").glob("*.py"), pkg / "outcomes.py"])
    return [(str(f.relative_to(pkg)), f.read_text()) for f in files]


def load_source(key):
    """(source, flops) stored by store_source, or None (also when the record was not
    written by this user's symgen: its HMAC does not verify)."""
    data = load_record("sources", "source", key)
    try:
        source, flops = data["source"], {int(k): v for k, v in data["flops"].items()}
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return (source, flops) if isinstance(source, str) else None


def store_source(key, source, flops):
    store_record("sources", "source", key, {"source": source, "flops": {str(k): v for k, v in flops.items()}})


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


MAC_NAME = "hmac"


def _valid(entry: Path) -> bool:
    """The entry's library is a regular file of ours that only we can write, and its
    HMAC (beside it) verifies: then, and only then, it may be loaded."""
    root = entry.parent
    lib = read_trusted(entry / LIBNAME)
    mac = read_trusted(entry / MAC_NAME, 200)
    return (
        lib is not None
        and mac is not None
        and verify(root, "library", entry.name, lib, mac.decode("ascii", "replace").strip())
    )


def cached_library(key: str):
    """(library path, build info) of the cache entry `key` if it is there and
    verifies (see _valid), else None: a manifest's kernel loads without its source."""
    if not (isinstance(key, str) and len(key) == 24 and all(c in "0123456789abcdef" for c in key)):
        return None
    entry = cache_root() / key
    t0 = time.perf_counter()
    if not _valid(entry):
        return None
    return entry / LIBNAME, {"cached": True, "seconds": time.perf_counter() - t0, "key": key}


def build(generated: str, defines: tuple) -> tuple:
    """Compile the generated header with the kernel template. Returns (library
    path, info dict with 'cached' and 'seconds'). Concurrent builds of the same
    key wait for one another; a truncated or corrupted entry is rebuilt."""
    root = cache_root()
    key = cache_key(generated, defines)
    entry = root / key
    t0 = time.perf_counter()
    if _valid(entry):
        return entry / LIBNAME, {"cached": True, "seconds": time.perf_counter() - t0, "key": key}
    with _locked(root / f"{key}.lock"):
        if _valid(entry):  # another process built it while we waited
            return entry / LIBNAME, {"cached": True, "seconds": time.perf_counter() - t0, "key": key}
        make_private_dir(entry)
        (entry / "sg_generated.h").write_text(generated)
        main = entry / "kernel.c"
        main.write_text('#include "sg_generated.h"\n#include "sg_kernel.c"\n')
        import subprocess  # here: a process whose kernels are cached never compiles

        cc, _ = compiler()
        # the first run of a kernel waits for the compiler (seconds): say so (the CLI shows INFO)
        log.info("symgen: compiling the kernel with %s (once: later runs load it from the cache)", Path(cc).name)
        tmp = _tmp_path(entry / LIBNAME)
        cmd = [
            cc,
            *base_flags(),
            "-shared",
            *[f"-D{d}" for d in defines],
            f"-DSG_W={simd_width()}",
            f"-I{entry}",
            f"-I{templates_dir()}",
            str(main),
            "-o",
            str(tmp),
            "-lm",
        ]
        r = subprocess.run(cmd, capture_output=True, text=True)
        logfile = entry / "build.log"
        logfile.write_text(" ".join(cmd) + "\n\n" + r.stdout + r.stderr)
        if r.returncode != 0:
            tmp.unlink(missing_ok=True)
            lines = (r.stderr or r.stdout).splitlines()  # from the first error: later ones follow from it
            first = next((i for i, line in enumerate(lines) if "error" in line.lower()), 0)
            more = len(lines) - first - 20
            tail = "\n".join(lines[first : first + 20]) + (f"\n... ({more} more lines in the log)" if more > 0 else "")
            raise BuildError(f"the C compiler failed on the generated kernel; full log: {logfile}\n{tail}")
        data = tmp.read_bytes()  # signed as compiled, before it is under its final name
        os.replace(tmp, entry / LIBNAME)
        _write_atomic(entry / MAC_NAME, sign(root, "library", key, data))
    seconds = time.perf_counter() - t0
    log.info("symgen: compiled in %.1f s (cache entry %s)", seconds, key)
    return entry / LIBNAME, {"cached": False, "seconds": seconds, "key": key}


def cache_info() -> dict:
    root = cache_root()
    entries = [p for p in root.iterdir() if p.is_dir() and p.name not in ("sources", "manifests")]
    size = sum(f.stat().st_size for p in entries for f in p.iterdir() if f.is_file())
    return {"path": str(root), "entries": len(entries), "bytes": size}


def cache_clear() -> int:
    root = cache_root()
    n = 0
    for p in root.iterdir():
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            n += p.name not in ("sources", "manifests")
        elif p.suffix == ".lock":
            p.unlink(missing_ok=True)
    return n
