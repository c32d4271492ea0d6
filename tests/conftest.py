"""Shared fixtures: one kernel per (Hamiltonian, scheme, mode) per test process,
built in a private cache directory so that the suite also tests cold builds. The
directory is made by the process that starts the run, before pytest-xdist starts its
workers: they inherit $SYMGEN_CACHE_DIR and so share it (kernels are stored atomically,
one build per key under a lock: symgen/build/cache.py), and the starting process alone
removes it when the run ends (unless $SYMGEN_CACHE_DIR was set beforehand)."""

import os
import shutil
import tempfile

import pytest

_OWN_CACHE = None
if not os.environ.get("SYMGEN_CACHE_DIR"):
    _OWN_CACHE = tempfile.mkdtemp(prefix="symgen-test-cache-")
    os.environ["SYMGEN_CACHE_DIR"] = _OWN_CACHE

import symgen  # noqa: E402
from symgen import models  # noqa: E402

_kernels = {}
_hams = {}


def ham(name, **kw):
    key = (name, tuple(sorted(kw.items())))
    if key not in _hams:
        _hams[key] = models.BUILTIN[name](**kw)
    return _hams[key]


def kernel(name, scheme, mode="symbolic", variational="auto", **kw):
    """variational=True for the tests of Kernel.variational: compiled in at once, not
    in a second kernel on the first call (docs/guide/kernels.md)."""
    key = (name, tuple(sorted(kw.items())), scheme, mode, variational)
    if key not in _kernels:
        _kernels[key] = symgen.compile(ham(name, **kw), scheme=scheme, mode=mode, variational=variational)
    return _kernels[key]


@pytest.fixture(scope="session")
def get_kernel():
    return kernel


@pytest.fixture(scope="session")
def get_ham():
    return ham


@pytest.fixture(scope="session")
def built_cache(tmp_path_factory):
    """A cache holding the kernel of helpers.CACHE_CHILD, built once in a child process:
    (cache directory, the child's report). Tests work on copies (helpers.copy_cache)."""
    from helpers import cache_child

    cache = tmp_path_factory.mktemp("built") / "cache"
    res = cache_child(cache)
    assert res["cached"] is False and res["status"] == "ok", res
    return cache, res


def pytest_unconfigure(config):
    """The run's kernel cache (about 11 MB) does not outlive the run. Under xdist this
    hook also runs in every worker, where _OWN_CACHE is None (the directory was set in
    the environment they inherited): only the starting process removes it, once, after
    its workers have stopped."""
    if _OWN_CACHE:
        shutil.rmtree(_OWN_CACHE, ignore_errors=True)
