"""``python -m jaxpursuit.cli``: the command line (used to start sweep workers)."""

import sys

from .main import main

sys.exit(main())
