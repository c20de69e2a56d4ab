"""``python -m motes`` runs the command-line tool."""

import sys

from motes.cli import main

sys.exit(main())
