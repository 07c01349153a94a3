"""``python -m mrta`` runs the command line."""

import sys

from mrta.cli import main

sys.exit(main())
