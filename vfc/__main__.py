"""`python -m vfc` runs the CLI."""

from vfc.cli import main

raise SystemExit(main())
