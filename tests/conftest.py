"""Shared fixtures: one kernel per (Hamiltonian, scheme, mode) per test session,
built in a private cache directory so that the suite also tests cold builds. The
directory is removed at the end of the session (unless $SYMGEN_CACHE_DIR chose it)."""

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


def kernel(name, scheme, mode="symbolic", **kw):
    key = (name, tuple(sorted(kw.items())), scheme, mode)
    if key not in _kernels:
        _kernels[key] = symgen.compile(ham(name, **kw), scheme=scheme, mode=mode)
    return _kernels[key]


@pytest.fixture(scope="session")
def get_kernel():
    return kernel


@pytest.fixture(scope="session")
def get_ham():
    return ham


@pytest.fixture(scope="session", autouse=True)
def _remove_own_cache():
    """The session's kernel cache (about 11 MB) does not outlive the session."""
    yield
    if _OWN_CACHE:
        shutil.rmtree(_OWN_CACHE, ignore_errors=True)
