"""``python -m cabdyn`` runs the command line."""

import sys

from cabdyn.cli import main

sys.exit(main())
