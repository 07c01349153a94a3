"""``python -m mrta`` runs the command line."""

import sys

from mrta.cli.main import main

sys.exit(main())
