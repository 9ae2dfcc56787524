"""Featurise many sequences on all cores."""

from __future__ import annotations

from functools import partial

import numpy as np

from ..util import default_jobs, valid_int
from .humanml3d import joints_to_hml263


def batch_joints_to_hml263(sequences, *, jobs: int | None = None, chunksize: int = 8, **options) -> list:
    """:func:`joints_to_hml263` of every sequence, in order, on ``jobs`` processes.

    Parameters
    ----------
    sequences : sequence of array_like, each (T_i, J, 3)
    jobs : int, optional
        Worker processes (default: all available CPUs; 1 runs in-process).
    chunksize : int
        Unused (kept for existing callers): :func:`motionkit.parallel.map_jobs` sends one sequence at a time.
    **options
        Keyword options of :func:`joints_to_hml263` (``variant``, ...).

    Returns
    -------
    list of np.ndarray, each (T_i - 1, 263) float32
    """
    from ..exceptions import MotionkitError
    from ..parallel import WorkerCrash, map_jobs

    jobs = default_jobs() if jobs is None else valid_int(jobs, name="jobs")
    function = partial(joints_to_hml263, **options)
    if jobs <= 1 or len(sequences) <= 1:
        return [function(sequence) for sequence in sequences]
    results = map_jobs(_apply, [np.asarray(s) for s in sequences], state=function, jobs=jobs)
    for index, result in enumerate(results):
        if isinstance(result, WorkerCrash):
            raise MotionkitError(f"sequence {index}: {result.message}")
    return results


def _apply(function, sequence):
    return function(sequence)
