"""Kernel manifests: what a compiled kernel needs at run time without its
Hamiltonian (dimension, parameter names, events, scheme, the library's cache key),
stored under a recipe key (symgen.tracing.recipes) and signed with the cache's
HMAC like the libraries and sources: a manifest that does not verify is never
used (the kernel is rebuilt and the manifest rewritten)."""

from __future__ import annotations

import json

from symgen.build.directory import _write_atomic, cache_root, make_private_dir, read_trusted, sign, verify

KIND = "manifest"
FOLDER = "manifests"


def _payload(key: str, manifest: dict) -> bytes:
    return json.dumps({"key": key, "manifest": manifest}, sort_keys=True).encode()


def store_manifest(key: str, manifest: dict) -> None:
    """Write the manifest under key, with its HMAC (atomically: readers see all or nothing)."""
    root = cache_root()
    d = root / FOLDER
    make_private_dir(d)
    mac = sign(root, KIND, key, _payload(key, manifest))
    _write_atomic(d / f"{key}.json", json.dumps({"manifest": manifest, "hmac": mac}, sort_keys=True))


def load_manifest(key: str) -> dict | None:
    """The manifest stored under key, or None: absent, not a file of ours, not JSON,
    or its HMAC does not verify (altered, planted, or stored under another key)."""
    root = cache_root()
    raw = read_trusted(root / FOLDER / f"{key}.json", 1 << 20)
    if raw is None:
        return None
    try:
        data = json.loads(raw)
        manifest = data["manifest"]
        if not isinstance(manifest, dict) or not verify(root, KIND, key, _payload(key, manifest), data.get("hmac")):
            return None
        return manifest
    except (ValueError, KeyError, TypeError):
        return None
