"""Benchmarks (never tests), one module per ``sloshval bench`` subject: ``step`` (µs per MuJoCo step by
passive path), ``sweep`` (a batched map's efficiency, with the real local Dask cluster of ``dask_local``),
``timestep`` (the default timestep's error), ``stability``, ``continuation``, ``engines``, ``fit``; and
``readme`` (the README's timings, ``make docs-numbers``)."""
