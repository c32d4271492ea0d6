# The documentation site: `pip install '.[docs]' && mkdocs serve` (or `mkdocs build --strict`, as CI does).
# Add a page: write docs/NAME.md and list it in `nav` below, in the section it belongs to.
# Only pages that exist may be listed: `mkdocs build --strict` fails on a missing page or a broken link.
site_name: symgen
site_description: Symbolic code generation of symplectic integrators for Hamiltonian systems, and symplectic ray tracing
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

# raw data and generated tables that pages include (docs/bench/tables.md is included by a performance page)
exclude_docs: |
  bench/tables.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - User guide:
      - Getting started: guide/getting-started.md
      - Schemes: guide/schemes.md
      - "Ensembles, parameters, output times": engine.md
      - Events and crossings: guide/events.md
      - Variational equations, Lyapunov exponents, MEGNO: guide/variational.md
      - What a kernel contains: guide/kernels.md
      - Ray tracing and rendering: guide/ray-tracing.md
      - Kerr black holes: guide/kerr.md
      - Building a scene in Python: guide/scenes.md
      - Scene files: guide/scene-files.md
      - Command line: guide/cli.md
      - Rendering on a cluster (Dask): guide/dask.md
      - Errors, outcomes and the cache: guide/errors-and-outcomes.md
      - Security and robustness: security.md
  - Reference:
      - Python API: reference/api.md
  - Explanation:
      - How symgen works: explanation/architecture.md
      - The cost counter: explanation/cost-counter.md
      - Derivative modes: explanation/derivative-modes.md
      - Numerics, and where the paper is wrong: explanation/numerics.md
      - Code generation of large Hamiltonians: codegen.md
  - Performance:
      - How it is measured: performance/index.md
      - Derivatives: performance/derivatives.md
      - Kernels and step control: performance/kernels.md
      - Start-up from the cache: performance/startup.md
      - Against other integrators: performance/peers.md
      - Speed against error: performance/work-precision.md
      - Dask tile sizes: performance/dask.md
      - N-body against heyoka.py: performance/nbody.md
  - Project:
      - Contributing: project/contributing.md
      - Changelog: project/changelog.md
      - Licence: project/license.md
