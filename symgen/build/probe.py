"""The C toolchain: the compiler, its flags (optimisation, -march, OpenMP) and the
target's SIMD width, probed once and remembered in the cache directory so that
loading a cached kernel runs no compiler at all."""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import tempfile
import warnings
from importlib import resources
from pathlib import Path

from symgen.build.directory import _write_atomic, cache_root, read_trusted, sign, verify
from symgen.errors import CompilerNotFoundError


def templates_dir() -> Path:
    """templates/ of a source checkout, else the copy installed as package data."""
    here = Path(__file__).resolve().parents[2] / "templates"  # symgen/build/probe.py -> checkout
    if (here / "sg_kernel.c").exists():
        return here
    return Path(str(resources.files("symgen.templates")))


def template_sources() -> dict:
    d = templates_dir()
    return {p.name: p.read_text() for p in sorted(d.glob("*.[ch]"))}


def _compiler_names():
    return [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]


def _probe_compiler():
    import subprocess  # the probes run once per cache: not in a process that reads the record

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
        "macOS: xcode-select --install) or point $CC at a compiler"
    )


# part of the record's key: a change of the probed flags re-probes old caches
_PROBE_VERSION = "flags 2"


def _try_compile(cc, flags, src="int main(void){return 0;}\n"):
    import subprocess

    with tempfile.TemporaryDirectory() as d:
        c = Path(d) / "probe.c"
        c.write_text(src)
        r = subprocess.run(
            [cc, *flags, str(c), "-o", str(Path(d) / "probe")], capture_output=True, text=True, timeout=60
        )
        return r.returncode == 0


def _probe_flags(cc):
    march = os.environ.get("SYMGEN_MARCH", "native")
    flags = ["-O3", "-std=gnu11", "-fPIC", "-fno-math-errno"]
    if march and _try_compile(cc, [f"-march={march}"]):
        flags.append(f"-march={march}")
        if _try_compile(cc, [f"-march={march}", "-mprefer-vector-width=512"]):
            flags.append("-mprefer-vector-width=512")  # gcc keeps AVX-512 at 256 bits otherwise
    flags.append("-fopenmp-simd")
    # gcc's -O3 turns the zero entries that the generated gradients store inside
    # their lane loops into one memset call each: with it one N-body trajectory
    # ran 2x slower and a packet 1.4-1.8x (benchmarks/nbody.py, kl6)
    if _try_compile(cc, ["-fno-tree-loop-distribute-patterns", "-Werror"]):
        flags.append("-fno-tree-loop-distribute-patterns")
    # no fused multiply-adds chosen by the compiler: it fuses a lane loop's
    # scalar copy (one trajectory) and its vector copy (a packet) differently,
    # so the two paths differed by round-off; unfused they agree bit for bit,
    # at the same speed (N-body kl6, gl8)
    if _try_compile(cc, ["-ffp-contract=off", "-Werror"]):
        flags.append("-ffp-contract=off")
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
    import subprocess

    march = [f for f in flags if f.startswith("-march")]
    macros = subprocess.run([cc, *march, "-dM", "-E", "-x", "c", "/dev/null"], capture_output=True, text=True).stdout
    return 8 if "__AVX512F__" in macros else 4 if "__AVX__" in macros else 2


def _record_payload(tc: dict) -> bytes:
    return json.dumps({k: tc[k] for k in ("cc", "version", "flags", "simd")}, sort_keys=True).encode()


def _load_record(root: Path, f: Path):
    """The stored toolchain if the record is ours, authentic (its HMAC verifies: a
    planted record could name any program as the compiler) and still valid."""
    raw = read_trusted(f, 1 << 20)
    if raw is None:
        return None
    try:
        tc = json.loads(raw)
        if not verify(root, "toolchain", f.name, _record_payload(tc), tc.get("hmac")):
            return None
        if not (
            os.access(tc["cc"], os.X_OK)
            and isinstance(tc["flags"], list)
            and int(tc["simd"]) in (1, 2, 4, 8, 16)
            and isinstance(tc["version"], str)
        ):
            return None  # stale: probe again
        return {k: tc[k] for k in ("cc", "version", "flags", "simd")}
    except (ValueError, KeyError, TypeError, AttributeError):
        return None


@functools.cache
def toolchain() -> dict:
    """Compiler, flags and SIMD width, probed once and remembered on disk (keyed by
    the compiler binary and the environment that steers the probes), so that
    loading a cached kernel runs no compiler at all."""
    ident = [_PROBE_VERSION] + [os.environ.get(v, "") for v in ("CC", "SYMGEN_MARCH", "SYMGEN_SIMD_WIDTH")]
    for name in _compiler_names():
        path = shutil.which(name)
        if path:
            st = os.stat(path)
            ident += [os.path.realpath(path), str(st.st_mtime_ns), str(st.st_size)]
            break
    key = hashlib.sha256("\0".join(ident).encode()).hexdigest()[:16]
    root = cache_root()
    f = root / f"toolchain-{key}.json"
    tc = _load_record(root, f)
    if tc is None:
        cc, ver = _probe_compiler()
        flags = _probe_flags(cc)
        tc = {"cc": cc, "version": ver, "flags": flags, "simd": _probe_simd(cc, flags)}
        _write_atomic(f, json.dumps({**tc, "hmac": sign(root, "toolchain", f.name, _record_payload(tc))}))
    if "-fopenmp" not in tc["flags"]:
        warnings.warn(
            f"the C compiler {tc['cc']} has no OpenMP support: kernels run single-threaded (install libgomp / use gcc)",
            RuntimeWarning,
            stacklevel=3,
        )
    return tc


@functools.cache
def compiler() -> tuple:
    """(path, version line) of the C compiler: $CC, else cc, gcc, clang."""
    tc = toolchain()
    return tc["cc"], tc["version"]


@functools.cache
def base_flags() -> tuple:
    """Optimisation flags, -march=$SYMGEN_MARCH (default native), OpenMP when it works."""
    return tuple(toolchain()["flags"])


@functools.cache
def simd_width() -> int:
    """Doubles per SIMD register of the target: $SYMGEN_SIMD_WIDTH, else detected
    from the compiler's predefined macros under -march (8 with AVX-512)."""
    return int(toolchain()["simd"])
