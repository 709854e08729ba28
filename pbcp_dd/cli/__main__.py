"""`python -m pbcp_dd.cli` runs the command line (as `python -m pbcp_dd` does)."""

import sys

from . import main

sys.exit(main())
