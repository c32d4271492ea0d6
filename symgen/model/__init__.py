"""Stage 0 of the pipeline: the Hamiltonian a user writes (validation and structure
analysis) and the built-in models."""
