"""``python -m postproc`` runs the command line."""
import sys

from postproc.cli import main

sys.exit(main())
