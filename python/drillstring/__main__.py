"""``python -m drillstring`` runs the command line (same as the ``drillstring`` script)."""

import sys

from .cli import main

sys.exit(main())
