"""Tools around the pipeline: the cost counter report, work-precision benchmarks,
the paper's figures, reference solutions, and the examples kept in generated/."""
