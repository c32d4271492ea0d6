"""Compiling generated C into a shared library, with compiler and OpenMP probing
and an on-disk cache keyed by a hash of everything that affects the binary."""
from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import json
import logging
import os
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from importlib import resources
from pathlib import Path

import sympy as sp

from .errors import BuildError, CompilerNotFoundError

log = logging.getLogger("symgen")
VERSION = "0.1.0"
LIBNAME = "libsgkernel.so"


def templates_dir() -> Path:
    """templates/ of a source checkout, else the copy installed as package data."""
    here = Path(__file__).resolve().parent.parent / "templates"
    if (here / "sg_kernel.c").exists():
        return here
    return Path(str(resources.files("symgen.templates")))


def template_sources() -> dict:
    d = templates_dir()
    return {p.name: p.read_text() for p in sorted(d.glob("*.[ch]"))}


def _compiler_names():
    return [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]


def _probe_compiler():
    names = _compiler_names()
    for name in names:
        path = shutil.which(name)
        if path:
            try:
                out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                continue
            if out.returncode == 0:
                return path, out.stdout.splitlines()[0] if out.stdout else name
    raise CompilerNotFoundError(
        f"no C compiler found (tried {', '.join(names)}); symgen compiles its kernels with one. "
        "Install gcc (Debian/Ubuntu: apt-get install gcc; Fedora: dnf install gcc; "
        "macOS: xcode-select --install) or point $CC at a compiler")


def _try_compile(cc, flags, src="int main(void){return 0;}\n"):
    with tempfile.TemporaryDirectory() as d:
        c = Path(d) / "probe.c"
        c.write_text(src)
        r = subprocess.run([cc, *flags, str(c), "-o", str(Path(d) / "probe")],
                           capture_output=True, text=True, timeout=60)
        return r.returncode == 0


def _probe_flags(cc):
    march = os.environ.get("SYMGEN_MARCH", "native")
    flags = ["-O3", "-std=gnu11", "-fPIC", "-fno-math-errno"]
    if march and _try_compile(cc, [f"-march={march}"]):
        flags.append(f"-march={march}")
        if _try_compile(cc, [f"-march={march}", "-mprefer-vector-width=512"]):
            flags.append("-mprefer-vector-width=512")   # gcc keeps AVX-512 at 256 bits otherwise
    flags.append("-fopenmp-simd")
    omp_src = "#include <omp.h>\nint main(void){return omp_get_max_threads() > 0 ? 0 : 1;}\n"
    if _try_compile(cc, ["-fopenmp", "-shared", "-fPIC"], omp_src) or _try_compile(cc, ["-fopenmp"], omp_src):
        flags.append("-fopenmp")
    return flags


def _probe_simd(cc, flags):
    env = os.environ.get("SYMGEN_SIMD_WIDTH")
    if env:
        if env not in ("1", "2", "4", "8", "16"):
            raise ValueError(f"SYMGEN_SIMD_WIDTH must be 1, 2, 4, 8 or 16, got {env!r}")
        return int(env)
    march = [f for f in flags if f.startswith("-march")]
    macros = subprocess.run([cc, *march, "-dM", "-E", "-x", "c", "/dev/null"],
                            capture_output=True, text=True).stdout
    return 8 if "__AVX512F__" in macros else 4 if "__AVX__" in macros else 2


@functools.lru_cache(maxsize=None)
def toolchain() -> dict:
    """Compiler, flags and SIMD width, probed once and remembered on disk (keyed by
    the compiler binary and the environment that steers the probes), so that
    loading a cached kernel runs no compiler at all."""
    ident = [os.environ.get(v, "") for v in ("CC", "SYMGEN_MARCH", "SYMGEN_SIMD_WIDTH")]
    for name in _compiler_names():
        path = shutil.which(name)
        if path:
            st = os.stat(path)
            ident += [os.path.realpath(path), str(st.st_mtime_ns), str(st.st_size)]
            break
    key = hashlib.sha256("\0".join(ident).encode()).hexdigest()[:16]
    f = cache_root() / f"toolchain-{key}.json"
    try:
        tc = json.loads(f.read_text())
        if not (os.access(tc["cc"], os.X_OK) and isinstance(tc["flags"], list)
                and int(tc["simd"]) in (1, 2, 4, 8, 16) and isinstance(tc["version"], str)):
            raise ValueError("stale or corrupted toolchain record: probe again")
    except (OSError, ValueError, KeyError, TypeError):
        cc, ver = _probe_compiler()
        flags = _probe_flags(cc)
        tc = {"cc": cc, "version": ver, "flags": flags, "simd": _probe_simd(cc, flags)}
        _write_atomic(f, json.dumps(tc))
    if "-fopenmp" not in tc["flags"]:
        warnings.warn(f"the C compiler {tc['cc']} has no OpenMP support: kernels run "
                      "single-threaded (install libgomp / use gcc)", RuntimeWarning, stacklevel=3)
    return tc


@functools.lru_cache(maxsize=None)
def compiler() -> tuple:
    """(path, version line) of the C compiler: $CC, else cc, gcc, clang."""
    tc = toolchain()
    return tc["cc"], tc["version"]


@functools.lru_cache(maxsize=None)
def base_flags() -> tuple:
    """Optimisation flags, -march=$SYMGEN_MARCH (default native), OpenMP when it works."""
    return tuple(toolchain()["flags"])


@functools.lru_cache(maxsize=None)
def simd_width() -> int:
    """Doubles per SIMD register of the target: $SYMGEN_SIMD_WIDTH, else detected
    from the compiler's predefined macros under -march (8 with AVX-512)."""
    return int(toolchain()["simd"])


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


def cache_key(source: str, defines: tuple) -> str:
    cc, ver = compiler()
    h = hashlib.sha256()
    for part in (VERSION, cc, ver, " ".join(base_flags()), str(simd_width()), " ".join(defines), source):
        h.update(part.encode())
        h.update(b"\0")
    for name, text in template_sources().items():
        h.update(name.encode() + b"\0" + text.encode() + b"\0")
    return h.hexdigest()[:24]


def source_key(ham, parts, mode, events) -> str:
    """Hash of everything the generated source depends on: the expressions (and
    split), the variables, the parameter names, the parts, the mode, the events
    and the code generator's own files."""
    h = hashlib.sha256()
    items = [VERSION, mode, repr(tuple(parts)), sp.srepr(ham.expr), repr([str(s) for s in ham.q]),
             repr([str(s) for s in ham.p]), repr([str(s) for s in ham.params]),
             sp.srepr(tuple(ham.parts())) if any(t in parts for t in (1, 2)) else "",
             repr([sp.srepr(sp.sympify(e)) for e in events])]
    here = Path(__file__).resolve().parent
    items += [(here / f).read_text() for f in ("cprint.py", "derivatives.py", "autodiff.py",
                                               "hamiltonian.py") if (here / f).exists()]
    for it in items:
        h.update(it.encode() + b"\0")
    return h.hexdigest()[:24]


def load_source(key):
    """(source, flops) stored by store_source, or None."""
    f = cache_root() / "sources" / f"{key}.json"
    try:
        data = json.loads(f.read_text())
        if hashlib.sha256(data["source"].encode()).hexdigest() != data["sha256"]:
            return None   # corrupted: regenerate (and overwrite)
        return data["source"], {int(k): v for k, v in data["flops"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def store_source(key, source, flops):
    d = cache_root() / "sources"
    d.mkdir(parents=True, exist_ok=True)
    _write_atomic(d / f"{key}.json", json.dumps({"source": source, "flops": flops,
                                                 "sha256": hashlib.sha256(source.encode()).hexdigest()}))


def _tmp_path(path: Path) -> Path:
    """A temporary name beside path, private to this process and thread (two
    threads probing or storing at once must not share one)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")


def _write_atomic(path: Path, text: str):
    tmp = _tmp_path(path)
    tmp.write_text(text)
    os.replace(tmp, path)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _valid(entry: Path) -> bool:
    lib, digest = entry / LIBNAME, entry / "sha256"
    return lib.exists() and digest.exists() and digest.read_text().strip() == _digest(lib)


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
        if _valid(entry):   # another process built it while we waited
            return entry / LIBNAME, {"cached": True, "seconds": time.perf_counter() - t0, "key": key}
        entry.mkdir(parents=True, exist_ok=True)
        (entry / "sg_generated.h").write_text(generated)
        main = entry / "kernel.c"
        main.write_text('#include "sg_generated.h"\n#include "sg_kernel.c"\n')
        cc, _ = compiler()
        tmp = _tmp_path(entry / LIBNAME)
        cmd = [cc, *base_flags(), "-shared", *[f"-D{d}" for d in defines], f"-DSG_W={simd_width()}",
               f"-I{entry}", f"-I{templates_dir()}", str(main), "-o", str(tmp), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        logfile = entry / "build.log"
        logfile.write_text(" ".join(cmd) + "\n\n" + r.stdout + r.stderr)
        if r.returncode != 0:
            tmp.unlink(missing_ok=True)
            lines = (r.stderr or r.stdout).splitlines()   # from the first error: later ones follow from it
            first = next((i for i, line in enumerate(lines) if "error" in line.lower()), 0)
            more = len(lines) - first - 20
            tail = "\n".join(lines[first:first + 20]) + (f"\n... ({more} more lines in the log)" if more > 0 else "")
            raise BuildError(f"the C compiler failed on the generated kernel; full log: {logfile}\n{tail}")
        os.replace(tmp, entry / LIBNAME)
        _write_atomic(entry / "sha256", _digest(entry / LIBNAME))
    seconds = time.perf_counter() - t0
    log.info("symgen: jit-compiled %s in %.2f s", key, seconds)
    return entry / LIBNAME, {"cached": False, "seconds": seconds, "key": key}


def cache_info() -> dict:
    root = cache_root()
    entries = [p for p in root.iterdir() if p.is_dir() and p.name != "sources"]
    size = sum(f.stat().st_size for p in entries for f in p.iterdir() if f.is_file())
    return {"path": str(root), "entries": len(entries), "bytes": size}


def cache_clear() -> int:
    root = cache_root()
    n = 0
    for p in root.iterdir():
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            n += p.name != "sources"
        elif p.suffix == ".lock":
            p.unlink(missing_ok=True)
    return n
