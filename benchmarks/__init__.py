"""The benchmark suite of jaxpursuit (``python -m benchmarks``; see ``run.py``)."""

import os

# Timings include compilation where they say so: never load programs from a persistent
# cache left by an earlier run (a benchmark that measures the warm cache sets its own).
os.environ.setdefault("JAXPURSUIT_CACHE", "off")
