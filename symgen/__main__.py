"""``python -m symgen``: the same as the ``symgen`` command."""

from symgen.cli import main

raise SystemExit(main())
