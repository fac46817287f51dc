"""python -m rins == the rins command."""

import sys

from .cli import main

sys.exit(main())
