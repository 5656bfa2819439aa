"""Benchmarks that run beside the package (peer comparisons)."""
