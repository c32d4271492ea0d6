"""Stage 1 of the pipeline: derivatives of H (symbolic, or dual numbers in autodiff
mode), rewrites of the expressions (shared reciprocals), and the C printer.
``symgen.generate`` (codegen/generate.py) runs the stages and keeps their results."""
