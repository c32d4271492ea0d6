"""Stage 3 of the pipeline: compile the generated C with the kernel templates into a
shared library, cached on disk (toolchain: the compiler; directory: where the cache
lives; cache: keys, stored sources, build())."""

from symgen.build.cache import LIBNAME, build, cache_clear, cache_info, cache_key, load_source, source_key, store_source
from symgen.build.directory import cache_root
from symgen.build.probe import base_flags, compiler, simd_width, template_sources, templates_dir, toolchain

__all__ = [
    "LIBNAME",
    "base_flags",
    "build",
    "cache_clear",
    "cache_info",
    "cache_key",
    "cache_root",
    "compiler",
    "load_source",
    "simd_width",
    "source_key",
    "store_source",
    "template_sources",
    "templates_dir",
    "toolchain",
]
