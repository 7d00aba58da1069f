"""`python -m dp_hil` = `dp-hil`."""

import sys

from dp_hil.cli import main

sys.exit(main())
