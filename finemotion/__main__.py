"""``python -m finemotion`` runs the command line."""

from finemotion.cli import main

raise SystemExit(main())
