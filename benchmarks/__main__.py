"""``python -m benchmarks [--quick | --full]``: the benchmark suite (see ``run.py``)."""

import sys

from .run import main

sys.exit(main())
