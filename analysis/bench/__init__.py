"""Benchmarks of voroskel: stage timings and peak memory over a size series."""
