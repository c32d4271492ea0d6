"""The cache directory: where it is, that only its owner can change it, and the
per-user secret key that authenticates what symgen stored there.

Whoever can write a cache directory could make the next process that loads from it
run their code (a library is loaded with dlopen, a toolchain record names the
compiler that runs). So a directory owned by someone else, or writable by group or
others, or below a directory that others can write (without the sticky bit), is
refused with a CacheError naming it and the override $SYMGEN_CACHE_DIR; what
symgen creates is private (directories 0700, the key 0600); and every library,
generated source and toolchain record carries an HMAC under the key, checked
before it is loaded or trusted (docs/security.md, "What is safe to load")."""

from __future__ import annotations

import atexit
import functools
import hashlib
import hmac
import json
import os
import shutil
import stat
import tempfile
import threading
import warnings
from pathlib import Path

from symgen.errors import CacheError

ENV = "SYMGEN_CACHE_DIR"
KEY_NAME = "secret.key"
KEY_BYTES = 32
MAX_RECORD_BYTES = 64 << 20  # a source record or library larger than this is not ours


def cache_root() -> Path:
    """$SYMGEN_CACHE_DIR, else ~/.cache/symgen, checked to be safe (CacheError
    otherwise). A location that cannot be created or written falls back, with a
    RuntimeWarning, to a private temporary directory removed at exit."""
    return _root(os.environ.get(ENV) or "", os.environ.get("HOME") or str(Path.home()))


def _refuse(path, why: str):
    raise CacheError(
        f"symgen will not use the cache directory {path}: {why}; whoever can change it "
        f"could run code in your processes. Fix its permissions (chmod 700, owned by you) "
        f"or set {ENV} to a private directory"
    )


def _check_dir(path: Path, st=None):
    """The cache directory itself: a real directory, ours, not writable by group or others."""
    st = st or os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        st = os.stat(path)  # a symlink we made ourselves is fine; its target is checked
    if not stat.S_ISDIR(st.st_mode):
        _refuse(path, "it is not a directory")
    if st.st_uid != os.geteuid():
        _refuse(path, f"it is owned by uid {st.st_uid}, not by you (uid {os.geteuid()})")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        _refuse(
            path,
            f"it is writable by {'others' if st.st_mode & stat.S_IWOTH else 'its group'} "
            f"(mode {stat.S_IMODE(st.st_mode):04o})",
        )


def _check_parents(path: Path):
    """Every directory above: owned by us or root, and writable by group or others
    only with the sticky bit (as /tmp), else someone could rename the cache away."""
    real = Path(os.path.realpath(path))
    for parent in real.parents:
        st = os.stat(parent)
        if st.st_uid not in (0, os.geteuid()):
            _refuse(path, f"the directory above it, {parent}, is owned by uid {st.st_uid}")
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not st.st_mode & stat.S_ISVTX:
            _refuse(
                path,
                f"the directory above it, {parent}, is writable by group or others "
                f"(mode {stat.S_IMODE(st.st_mode):04o}) without the sticky bit",
            )


def _make_private(path: Path):
    """Create path and its missing parents with mode 0700."""
    missing = []
    p = path
    while not os.path.lexists(p):
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        try:
            os.mkdir(d, 0o700)
        except FileExistsError:  # another process made it meanwhile: checked below
            pass


def _writable(path: Path):
    fd, probe = tempfile.mkstemp(dir=path, prefix=".write-test-")
    os.close(fd)
    os.unlink(probe)


@functools.cache
def _root(configured: str, home: str) -> Path:
    root = Path(os.path.abspath(configured or os.path.join(home, ".cache", "symgen")))
    try:
        _make_private(root)
        st = os.lstat(root)
    except OSError as e:
        return _private_fallback(root, e)
    _check_dir(root, st)
    _check_parents(root)
    try:
        _writable(root)
    except OSError as e:
        return _private_fallback(root, e)
    _key(str(root))  # created or checked now: a bad key is refused before any use
    return root


def _private_fallback(root: Path, err: OSError) -> Path:
    """A fresh mkdtemp directory (0700, unpredictable name), removed at exit: never a
    shared, predictable name that another user could have made first."""
    d = Path(tempfile.mkdtemp(prefix="symgen-cache-"))
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    warnings.warn(
        f"symgen cache {root} is not writable ({err.strerror or err}); using the private "
        f"temporary directory {d} for this process (set {ENV} to keep kernels across runs)",
        RuntimeWarning,
        stacklevel=4,
    )
    _check_parents(d)
    _key(str(d))
    return d


# --- the secret key and what it authenticates ------------------------------------------------
@functools.cache
def _key(root: str) -> bytes:
    path = Path(root) / KEY_NAME
    if not os.path.lexists(path):
        tmp = _tmp_path(path)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        try:
            os.write(fd, os.urandom(KEY_BYTES))
        finally:
            os.close(fd)
        try:
            os.link(tmp, path)  # all or nothing; if another process won, its key is used
        except FileExistsError:
            pass
        finally:
            os.unlink(tmp)
    try:
        data, st = _read_owned(path, KEY_BYTES + 1)
    except OSError as e:
        raise CacheError(
            f"cannot read the symgen cache key {path} ({e.strerror or e}); remove it or set {ENV} to another directory"
        ) from None
    if st.st_mode & 0o077:
        raise CacheError(
            f"the symgen cache key {path} is readable or writable by others "
            f"(mode {stat.S_IMODE(st.st_mode):04o}): anyone who read it can forge cache "
            f"entries. Delete the cache directory, or set {ENV} to a new private directory"
        )
    if len(data) != KEY_BYTES:
        raise CacheError(
            f"the symgen cache key {path} is damaged ({len(data)} bytes, not {KEY_BYTES}); "
            f"delete it (every cached kernel is then rebuilt) or set {ENV} elsewhere"
        )
    return data


def _read_owned(path: Path, limit: int):
    """(bytes, stat) of a regular file owned by us and not writable by group or
    others, not through a symlink, at most limit bytes; OSError otherwise."""
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid() or st.st_mode & 0o022:
            raise PermissionError(f"{path} is not a regular file of yours that only you can write")
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, min(1 << 20, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > limit:
            raise OSError(f"{path} is larger than {limit} bytes")
        return b"".join(chunks), st
    finally:
        os.close(fd)


def sign(root: Path, kind: str, name: str, data: bytes) -> str:
    """HMAC-SHA256 under the cache's key of what is stored as (kind, name)."""
    msg = kind.encode() + b"\0" + name.encode() + b"\0" + data
    return hmac.new(_key(str(root)), msg, hashlib.sha256).hexdigest()


def verify(root: Path, kind: str, name: str, data: bytes, mac) -> bool:
    return isinstance(mac, str) and hmac.compare_digest(sign(root, kind, name, data), mac)


def read_trusted(path: Path, limit: int = MAX_RECORD_BYTES):
    """The bytes of a cache file if it is a regular file of ours that only we can
    write (else None): authenticating its content is the caller's job (verify)."""
    try:
        return _read_owned(path, limit)[0]
    except OSError:
        return None


def make_private_dir(path: Path):
    """A directory inside the cache, 0700 (checked if it exists)."""
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        _check_dir(path)


def _tmp_path(path: Path) -> Path:
    """A temporary name beside path, private to this process and thread (two
    threads probing or storing at once must not share one)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")


def _write_atomic(path: Path, text: str):
    tmp = _tmp_path(path)
    tmp.write_text(text)
    os.replace(tmp, path)


def _record_payload(key: str, record: dict) -> bytes:
    return json.dumps({"key": key, **record}, sort_keys=True).encode()


def store_record(folder: str, kind: str, key: str, record: dict) -> None:
    """A JSON record (generated source, manifest) stored under key in the cache's
    folder with its HMAC, atomically: readers see all of it or nothing."""
    root = cache_root()
    d = root / folder
    make_private_dir(d)
    mac = sign(root, kind, key, _record_payload(key, record))
    _write_atomic(d / f"{key}.json", json.dumps({**record, "hmac": mac}, sort_keys=True))


def load_record(folder: str, kind: str, key: str, limit: int = MAX_RECORD_BYTES) -> dict | None:
    """The record store_record stored under key, or None: absent, not a file of ours,
    not JSON, or its HMAC does not verify (altered, planted, or under another key)."""
    root = cache_root()
    raw = read_trusted(root / folder / f"{key}.json", limit)
    if raw is None:
        return None
    try:
        data = json.loads(raw)
        mac = data.pop("hmac", None)
        return data if verify(root, kind, key, _record_payload(key, data), mac) else None
    except (ValueError, TypeError, AttributeError):
        return None
