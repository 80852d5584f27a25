"""``python -m tmpopt``: the command line."""

import sys

from tmpopt.cli import main

sys.exit(main())
