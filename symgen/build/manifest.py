"""Kernel manifests: what a compiled kernel needs at run time without its
Hamiltonian (dimension, parameter names, events, scheme, the library's cache key),
stored under a recipe key (symgen.tracing.recipes) and signed with the cache's
HMAC like the libraries and sources: a manifest that does not verify is never
used (the kernel is rebuilt and the manifest rewritten)."""

from __future__ import annotations

from symgen.build.directory import load_record, store_record

KIND = "manifest"
FOLDER = "manifests"


def store_manifest(key: str, manifest: dict) -> None:
    """Write the manifest under key, with its HMAC (atomically: readers see all or nothing)."""
    store_record(FOLDER, KIND, key, {"manifest": manifest})


def load_manifest(key: str) -> dict | None:
    """The manifest stored under key, or None: absent, not a file of ours, not JSON,
    or its HMAC does not verify (altered, planted, or stored under another key)."""
    data = load_record(FOLDER, KIND, key, 1 << 20)
    manifest = data.get("manifest") if data is not None else None
    return manifest if isinstance(manifest, dict) else None
