"""``python -m mm_casadi``: the ``mm-casadi`` command line."""
from .cli import main

raise SystemExit(main())
