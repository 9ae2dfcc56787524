"""Moved to :mod:`motionkit.parallel` (the one process pool, also used outside the converters)."""

from ..parallel import WorkerCrash, default_jobs, map_jobs, no_progress, single_thread_blas

__all__ = ["map_jobs", "WorkerCrash", "single_thread_blas", "default_jobs", "no_progress"]
