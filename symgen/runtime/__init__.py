"""Stage 4 of the pipeline: the compiled kernel loaded through cffi, the checks of
its arguments, its results, and the threads that run it."""
