"""Benchmark studies: the engine, the cell store, each study and its report."""
