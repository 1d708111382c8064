"""Benchmarks: each module has ``main(quick=False) -> dict`` and prints a table."""
