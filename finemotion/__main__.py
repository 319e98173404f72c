"""``python -m finemotion`` runs the command line."""

import sys

from finemotion.cli import main

sys.exit(main())
