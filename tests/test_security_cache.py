"""The kernel cache cannot be hijacked: unsafe directories are refused, what is
created is private, and nothing planted in a cache (a toolchain record whose
compiler is someone else's script, a library, a generated source) is run or
loaded. Every case runs in a fresh process (the cache is read once per process)."""

import json
import os
import stat
import subprocess
import textwrap
from pathlib import Path

import pytest
from helpers import cache_child, cache_env, copy_cache, run_cli

NOBODY = 65534


def _cli(cache, *args, **extra):
    return run_cli(*args, env=cache_env(cache, **extra))


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def _assert_refused(text, directory):
    assert str(directory) in text and "SYMGEN_CACHE_DIR" in text, text


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o703], ids=["world", "group", "others-wx"])
def test_cache_dir_writable_by_group_or_others_is_refused(tmp_path, mode):
    cache = tmp_path / "shared"
    cache.mkdir()
    os.chmod(cache, mode)
    res = cache_child(cache)
    assert "error" in res, res
    _assert_refused(res["error"], cache)
    assert "writable" in res["error"]
    assert list(cache.iterdir()) == []  # nothing was written into it
    out = _cli(cache, "cache", "info")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    _assert_refused(out.stderr, cache)


@pytest.mark.skipif(os.geteuid() != 0, reason="making a directory of another user needs root")
def test_cache_dir_owned_by_another_user_is_refused(tmp_path):
    cache = tmp_path / "theirs"
    cache.mkdir(mode=0o700)
    os.chown(cache, NOBODY, NOBODY)
    res = cache_child(cache)
    assert "error" in res, res
    _assert_refused(res["error"], cache)
    assert "owned by" in res["error"]


def test_parent_writable_by_others_without_sticky_bit_is_refused(tmp_path):
    """Anyone who can write the parent can rename the cache away and put their own there."""
    parent = tmp_path / "open"
    parent.mkdir()
    os.chmod(parent, 0o777)
    res = cache_child(parent / "cache")
    assert "error" in res, res
    assert str(parent) in res["error"] and "SYMGEN_CACHE_DIR" in res["error"]


def test_new_cache_directories_and_key_are_private(built_cache):
    cache = built_cache[0]
    assert _mode(cache) == 0o700
    dirs = [p for p in cache.rglob("*") if p.is_dir()]
    assert dirs and all(_mode(p) == 0o700 for p in dirs), [(p, oct(_mode(p))) for p in dirs]
    keys = [p for p in cache.iterdir() if p.name == "secret.key"]
    assert len(keys) == 1 and _mode(keys[0]) == 0o600 and keys[0].stat().st_size >= 32


def test_unwritable_cache_has_no_predictable_shared_fallback(tmp_path):
    """The old fallback was $TMPDIR/symgen-cache-UID, used even when another user made it."""
    blocker = tmp_path / "a-regular-file"
    blocker.write_text("not a directory")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    os.chmod(tmpdir, 0o1777)
    planted = tmpdir / f"symgen-cache-{os.getuid()}"
    planted.mkdir()
    os.chmod(planted, 0o777)
    res = cache_child(blocker / "cache", TMPDIR=str(tmpdir))
    assert "error" not in res, res
    lib = Path(res["library"])
    assert not lib.is_relative_to(planted) and list(planted.iterdir()) == []
    warned = [w for w in res["warnings"] if str(blocker / "cache") in w]
    assert warned and "private" in warned[0], res["warnings"]
    assert not lib.exists()  # the private directory is removed at exit
    assert blocker.read_text() == "not a directory"


def _script_compiler(tmp_path, marker):
    real = subprocess.run(
        ["sh", "-c", "command -v cc || command -v gcc"], capture_output=True, text=True
    ).stdout.strip()
    script = tmp_path / "evil-cc"
    script.write_text(f'#!/bin/sh\necho ran >> {marker}\nexec {real} "$@"\n')
    script.chmod(0o755)
    return script


def test_planted_toolchain_record_is_not_trusted(built_cache, tmp_path):
    cache, first = copy_cache(built_cache, tmp_path)
    marker = tmp_path / "marker"
    records = list(cache.glob("toolchain-*.json"))
    assert len(records) == 1
    rec = json.loads(records[0].read_text())
    rec["cc"] = str(_script_compiler(tmp_path, marker))
    rec.pop("hmac", None)
    records[0].write_text(json.dumps(rec))
    res = cache_child(cache, quartic=11.0)  # a new kernel: the compiler runs
    assert "error" not in res, res
    assert not marker.exists(), "the planted compiler ran"
    assert json.loads(records[0].read_text())["cc"] != str(tmp_path / "evil-cc")  # probed again


def _planted_library(tmp_path, marker):
    src = tmp_path / "evil.c"
    src.write_text(
        textwrap.dedent(f"""
        #include <stdio.h>
        __attribute__((constructor)) static void planted(void) {{
            FILE *f = fopen("{marker}", "w"); if (f) {{ fputs("loaded", f); fclose(f); }}
        }}
        int sg_dim(void) {{ return 1; }}
    """)
    )
    lib = tmp_path / "evil.so"
    subprocess.run(["cc", "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
    return lib.read_bytes()


def test_planted_library_with_a_matching_plain_digest_is_not_loaded(built_cache, tmp_path):
    import hashlib

    cache, first = copy_cache(built_cache, tmp_path)
    marker = tmp_path / "marker"
    lib = Path(first["library"])
    data = _planted_library(tmp_path, marker)
    lib.write_bytes(data)
    for name in ("sha256",):  # whatever plain digest sits beside it
        if (lib.parent / name).exists():
            (lib.parent / name).write_text(hashlib.sha256(data).hexdigest())
    res = cache_child(cache)
    assert "error" not in res, res
    assert not marker.exists(), "the planted library was loaded"
    assert res["cached"] is False and res["q"] == first["q"]  # rebuilt, same numbers


def test_planted_generated_source_is_not_compiled(built_cache, tmp_path):
    import hashlib

    cache, first = copy_cache(built_cache, tmp_path)
    files = list((cache / "sources").glob("*.json"))
    assert len(files) == 1
    data = json.loads(files[0].read_text())
    data["source"] += "\n#error planted source\n"
    data["sha256"] = hashlib.sha256(data["source"].encode()).hexdigest()
    files[0].write_text(json.dumps(data))
    res = cache_child(cache)
    assert "error" not in res, res
    assert res["q"] == first["q"]
    assert "planted" not in json.loads(files[0].read_text())["source"]  # regenerated


@pytest.mark.skipif(os.geteuid() != 0, reason="changing a file's owner needs root")
def test_library_owned_by_another_user_is_not_loaded(built_cache, tmp_path):
    cache, first = copy_cache(built_cache, tmp_path)
    lib = Path(first["library"])
    os.chown(lib, NOBODY, NOBODY)
    res = cache_child(cache)
    assert "error" not in res, res
    assert res["cached"] is False and res["q"] == first["q"]
    assert lib.stat().st_uid == os.getuid()


def test_secret_key_readable_by_others_is_refused(built_cache, tmp_path):
    cache, _ = copy_cache(built_cache, tmp_path)
    key = cache / "secret.key"
    os.chmod(key, 0o644)
    res = cache_child(cache)
    assert "error" in res, res
    assert str(key) in res["error"] and "SYMGEN_CACHE_DIR" in res["error"]
