"""Timing helper shared by the benchmark scripts."""

import time

import numpy as np


def median_time(function, repeat: int) -> float:
    """Median wall time (seconds) of ``repeat`` calls of ``function()``."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))
