"""``python -m cabdyn`` runs the command line."""

from cabdyn.cli import console

console()
