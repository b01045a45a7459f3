"""The benchmark suite of jaxpursuit (``python -m benchmarks``; see ``run.py``)."""

import os

# Timings include compilation where they say so: never load programs from a persistent
# cache left by an earlier run or named in the environment (a benchmark that measures the
# warm cache sets its own).
os.environ["JAXPURSUIT_CACHE"] = "off"
# The package computes in float64 and leaves JAX's 64-bit mode to its user: on for every
# benchmark (read when JAX is imported, after this) and the processes they start.
os.environ["JAX_ENABLE_X64"] = "1"
