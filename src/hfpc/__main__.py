"""``python -m hfpc``: the command line."""

from hfpc.cli import main

raise SystemExit(main())
