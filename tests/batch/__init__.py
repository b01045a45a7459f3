"""Chunked runs over several processes (JAX distributed runtime, loopback only)."""
