"""Experiments built from many runs: stability, tuning, benchmarks, parallel execution."""
