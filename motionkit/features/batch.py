"""Featurise many sequences on all cores."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from functools import partial

import numpy as np

from ..util import default_jobs
from .humanml3d import joints_to_hml263


def batch_joints_to_hml263(sequences, *, jobs: int | None = None, chunksize: int = 8, **options) -> list:
    """:func:`joints_to_hml263` of every sequence, in order, on ``jobs`` processes.

    Parameters
    ----------
    sequences : sequence of array_like, each (T_i, J, 3)
    jobs : int, optional
        Worker processes (default: all available CPUs; 1 runs in-process).
    chunksize : int
        Sequences sent to a worker at a time.
    **options
        Keyword options of :func:`joints_to_hml263` (``variant``, ...).

    Returns
    -------
    list of np.ndarray, each (T_i - 1, 263) float32
    """
    jobs = default_jobs() if jobs is None else int(jobs)
    function = partial(joints_to_hml263, **options)
    if jobs <= 1 or len(sequences) <= 1:
        return [function(sequence) for sequence in sequences]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(function, [np.asarray(s) for s in sequences], chunksize=chunksize))
