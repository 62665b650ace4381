"""Benchmarks (never tests): the sweep bench and a real local Dask cluster."""
