"""Shared fixtures: one kernel per (Hamiltonian, scheme, mode) per test session,
built in a private cache directory so that the suite also tests cold builds."""
import os
import tempfile

import pytest

os.environ.setdefault("SYMGEN_CACHE_DIR", tempfile.mkdtemp(prefix="symgen-test-cache-"))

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
