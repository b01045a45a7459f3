"""The benchmark suite of jaxpursuit (``python -m benchmarks``; see ``run.py``)."""

import os

# Timings include compilation where they say so: never load programs from a persistent
# cache left by an earlier run or named in the environment (a benchmark that measures the
# warm cache sets its own).
os.environ["JAXPURSUIT_CACHE"] = "off"
