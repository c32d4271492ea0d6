"""The on-disk kernel cache: concurrent builds, corrupted entries, an unusable
location, and `symgen cache info|clear`. Everything that loads a library runs
in a fresh process (dlopen caches by path inside one process)."""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from helpers import CACHE_CHILD, cache_child, cache_env, copy_cache, run_cli, run_python

import symgen
from symgen.build import cache as build


def _libraries(cache):
    return sorted(Path(cache).rglob(build.LIBNAME))


def test_four_processes_compiling_at_once_make_one_build(tmp_path):
    cache, go = tmp_path / "cache", tmp_path / "go"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", CACHE_CHILD, "7", str(go)],
            env=cache_env(cache),
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for _ in range(4)
    ]
    try:
        for pr in procs:  # all four have imported sympy and symgen and wait for the signal
            assert pr.stdout.readline().strip() == "ready", pr.stderr.read()
        go.write_text("")
        results = []
        for pr in procs:
            out, err = pr.communicate(timeout=300)
            assert pr.returncode == 0, err[-3000:]
            results.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        for pr in procs:
            pr.kill()
    assert sorted(r["cached"] for r in results) == [False, True, True, True]
    assert len({r["library"] for r in results}) == 1 and len({r["q"] for r in results}) == 1
    assert all(r["status"] == "ok" and r["drift"] < 1e-10 for r in results), results
    entries = [p for p in cache.iterdir() if p.is_dir() and p.name != "sources"]
    assert len(entries) == 1, entries
    assert _libraries(cache) == [entries[0] / build.LIBNAME]
    assert len(list(cache.rglob("build.log"))) == 1
    assert build._valid(entries[0])
    assert not list(cache.rglob("*.tmp")), "temporary files left behind"


def _truncate(lib):
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 2])


def _flip(lib):
    data = bytearray(lib.read_bytes())
    for i in range(len(data) // 3, len(data) // 3 + 64):
        data[i] ^= 0xFF
    lib.write_bytes(bytes(data))


def _empty(lib):
    lib.write_bytes(b"")


def _bad_digest(lib):
    (lib.parent / build.MAC_NAME).write_text("0" * 64)


def _no_digest(lib):
    (lib.parent / build.MAC_NAME).unlink()


def _deleted(lib):
    lib.unlink()


@pytest.mark.parametrize(
    "corrupt", [_truncate, _flip, _empty, _bad_digest, _no_digest, _deleted], ids=lambda f: f.__name__.strip("_")
)
def test_corrupted_library_is_detected_and_rebuilt(built_cache, tmp_path, corrupt):
    cache, first = copy_cache(built_cache, tmp_path)
    lib = Path(first["library"])
    assert build._valid(lib.parent)
    corrupt(lib)
    assert not build._valid(lib.parent)
    second = cache_child(cache)  # a new process: nothing of the old library is loaded
    assert second["cached"] is False and second["library"] == first["library"]
    assert second["q"] == first["q"] and second["status"] == "ok"
    assert build._valid(lib.parent)  # so the next process loads it from the cache
    assert len(_libraries(cache)) == 1


def _source_file(cache):
    files = list((Path(cache) / "sources").glob("*.json"))
    assert len(files) == 1, files
    return files[0]


def _tamper_source(f):
    data = json.loads(f.read_text())
    data["source"] = data["source"].replace("*", "/", 3) + "\n#error tampered\n"
    f.write_text(json.dumps(data))


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda f: f.write_text(f.read_text()[:100]),  # truncated JSON
        lambda f: f.write_bytes(b"\x00\xff" * 50),  # garbage
        _tamper_source,  # valid JSON, wrong code
        lambda f: f.write_text('{"source": 1, "flops": []}'),
    ],
    ids=["truncated", "garbage", "tampered", "wrong-types"],
)
def test_corrupted_generated_source_is_regenerated(built_cache, tmp_path, corrupt):
    cache, first = copy_cache(built_cache, tmp_path)
    f = _source_file(cache)
    good = f.read_text()
    corrupt(f)
    second = cache_child(cache)
    assert second["q"] == first["q"] and second["status"] == "ok"
    assert second["cached"] is True  # the same source, so the same (intact) library
    assert len(_libraries(cache)) == 1
    assert json.loads(f.read_text())["source"] == json.loads(good)["source"]  # rewritten


@pytest.mark.parametrize(
    "record",
    ["garbage {", '{"cc": "/nonexistent/cc", "version": "x", "flags": [], "simd": 4}', '{"cc": 3}', "[]"],
    ids=["garbage", "missing-compiler", "wrong-types", "list"],
)
def test_corrupted_toolchain_record_is_probed_again(built_cache, tmp_path, record):
    cache, first = copy_cache(built_cache, tmp_path)
    records = list(cache.glob("toolchain-*.json"))
    assert len(records) == 1
    good = json.loads(records[0].read_text())
    records[0].write_text(record)
    second = cache_child(cache)
    assert second["q"] == first["q"] and second["cached"] is True
    assert json.loads(records[0].read_text()) == good  # probed again and rewritten


def test_unusable_cache_location_falls_back_with_a_warning(tmp_path):
    blocker = tmp_path / "a-regular-file"
    blocker.write_text("not a directory")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    res = cache_child(blocker / "cache", TMPDIR=str(tmpdir))
    warned = [w for w in res["warnings"] if w.startswith("RuntimeWarning") and "not writable" in w]
    assert warned and str(blocker / "cache") in warned[0]
    assert res["status"] == "ok" and Path(res["library"]).is_relative_to(tmpdir)
    fallback = Path(res["library"]).relative_to(tmpdir).parts[0]
    assert fallback.startswith("symgen-cache-") and fallback != f"symgen-cache-{os.getuid()}"  # unpredictable
    assert str(tmpdir / fallback) in warned[0] and "private" in warned[0]
    assert not (tmpdir / fallback).exists()  # removed when the process exits
    assert blocker.read_text() == "not a directory"


def test_cache_root_fallback_in_process(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("SYMGEN_CACHE_DIR", str(blocker / "cache"))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with pytest.warns(RuntimeWarning, match=r"symgen cache .*cache is not writable .*; using the private"):
        root = build.cache_root()
    assert root.parent == tmp_path and root.name.startswith("symgen-cache-") and root.is_dir()
    assert os.stat(root).st_mode & 0o777 == 0o700


def _cli(cache, *args):
    out = run_cli(*args, env=cache_env(cache))
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_cli_cache_info_and_clear(built_cache, tmp_path):
    assert _cli(tmp_path / "empty", "cache", "info").startswith(f"{tmp_path / 'empty'}: 0 kernels")
    cache, first = copy_cache(built_cache, tmp_path)
    info = _cli(cache, "cache", "info")
    assert info.startswith(f"{cache}: 1 kernels") and "MB" in info
    assert _cli(cache, "cache", "clear").strip() == "removed 1 kernels"
    assert _libraries(cache) == [] and not list(cache.glob("*.lock"))
    assert _cli(cache, "cache", "info").startswith(f"{cache}: 0 kernels")
    again = cache_child(cache)  # and the cache works after clearing
    assert again["cached"] is False and again["q"] == first["q"]


def test_cli_reports_symgen_errors_without_a_traceback(tmp_path):
    out = run_cli("render", tmp_path / "missing.toml", env=cache_env(tmp_path / "cache"))
    assert out.returncode == 2 and "symgen: error:" in out.stderr and "does not exist" in out.stderr
    assert "Traceback" not in out.stderr


def test_threads_storing_the_same_cache_record_at_once(tmp_path, monkeypatch):
    """Two threads of one process used to share a temporary file name (it had
    only the pid): the second os.replace then failed with FileNotFoundError
    (seen when the test session built kernels in two threads)."""
    import threading

    monkeypatch.setenv("SYMGEN_CACHE_DIR", str(tmp_path))
    errors = []

    def store():
        try:
            for _ in range(300):
                build.store_source("k" * 16, "int x;", {0: 1})
        except Exception as e:
            errors.append(repr(e))

    threads = [threading.Thread(target=store) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert build.load_source("k" * 16) == ("int x;", {0: 1})


def test_source_key_covers_the_whole_code_generator():
    """A change in any module of model/ or codegen/ (reciprocals included) or in the
    outcome list must change the key of the generated source."""
    names = {name for name, _ in build.generator_sources()}
    assert {
        "codegen/reciprocals.py",
        "codegen/cprint.py",
        "codegen/autodiff.py",
        "codegen/derivatives.py",
        "codegen/generate.py",
        "model/hamiltonian.py",
        "outcomes.py",
    } <= names
    assert all(text for _, text in build.generator_sources())


def test_source_key_changes_when_a_generator_file_changes(monkeypatch):
    ham = symgen.models.harmonic()
    before = build.source_key(ham, (0,), "symbolic", ())
    real = build.generator_sources()
    edited = [(n, t + "\n# edited\n" if n == "codegen/reciprocals.py" else t) for n, t in real]
    monkeypatch.setattr(build, "generator_sources", lambda: edited)
    assert build.source_key(ham, (0,), "symbolic", ()) != before


def test_a_scene_from_the_cache_runs_no_code_generator():
    """A new process that finds a scene's kernel in the cache traces without importing
    the code generator (sympy's C printers) or the TOML reader: `import symgen` does not
    load them, and a cached trace does not need them."""
    symgen.trace(
        symgen.scenes.kerr(a=0.5, camera=symgen.Camera((-30, 0, 0), (0, 0, 0), width=2, height=2)),
        [-30, 0, 0],
        [1, 0.1, 0],
    )
    code = (
        "import sys, symgen\n"
        "lazy = ['symgen.codegen.generate', 'symgen.codegen.cprint', 'symgen.tools.cost', 'symgen.tracing.scenefile']\n"
        "before = [m for m in lazy if m in sys.modules]\n"
        "sc = symgen.scenes.kerr(a=0.5, camera=symgen.Camera((-30, 0, 0), (0, 0, 0), width=2, height=2))\n"
        "r = symgen.trace(sc, [-30, 0, 0], [0, 1, 0])\n"
        "print(before, [m for m in lazy if m in sys.modules], r.status[0], symgen.generate.__module__)\n"
    )
    out = run_python("-c", code)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["[]", "[]", "sky", "symgen.codegen.generate"], out.stdout
