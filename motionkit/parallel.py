"""Run ``job(state, item)`` over items in worker processes (or in this process), in order.

- ``jobs == 1`` runs in this process, with the same single-thread BLAS limit as
  the workers, so that floating-point sums (MFCC, mel filters) and therefore the
  outputs do not depend on ``--jobs``;
- workers are forked where possible (numpy and librosa already imported), get
  the run's ``state`` once through the pool initializer (it may hold a body
  model of 100 MB), and die with their parent (``PR_SET_PDEATHSIG`` on Linux,
  a watchdog thread on the parent pid elsewhere);
- a worker that crashes (segfault, killed for memory) fails the item it was
  running, never the corpus: the unfinished items are rerun one per fresh worker
  and the one whose worker dies again gets a :class:`WorkerCrash` result.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Callable

from .util import default_jobs  # noqa: F401  (re-exported: the one default)

__all__ = ["map_jobs", "WorkerCrash", "single_thread_blas", "default_jobs"]

# State of a worker process, set once by its initializer (only ever in a child process).
_STATE = None


@dataclass(frozen=True)
class WorkerCrash:
    """Result of an item whose worker process died (crash, signal, out of memory)."""

    message: str


def single_thread_blas():
    """Context manager limiting BLAS / OpenMP pools to one thread (no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: results could then depend on --jobs in the last bits
        return contextlib.nullcontext()
    return threadpool_limits(1)


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1
            libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:  # also covers systems without prctl
        import time

        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="motionkit-parent-watchdog").start()


def _init_worker(state, parent_pid: int) -> None:
    global _STATE
    _die_with_parent(parent_pid)
    # Ctrl-C is handled by the parent, which cancels the pool; a worker
    # printing its own KeyboardInterrupt traceback would only add noise.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STATE = state
    # One BLAS thread per worker: with N processes on N cores, OpenBLAS's own
    # threads only oversubscribe (librosa's features run ~3x faster on 2 cores).
    _STATE_LIMITS.append(single_thread_blas())


_STATE_LIMITS: list = []


def _call(job_and_item):
    job, item = job_and_item
    return job(_STATE, item)


def _executor(jobs: int, state):
    methods = multiprocessing.get_all_start_methods()
    # fork starts workers in milliseconds with numpy (and librosa with its numba
    # functions) already imported and compiled.
    context = multiprocessing.get_context("fork" if "fork" in methods and sys.platform != "darwin" else "spawn")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker,
                               initargs=(state, os.getpid()))


def _run_in_process(job, items, state, bar) -> list:
    results = []
    with single_thread_blas():
        for item in items:
            results.append(job(state, item))
            bar.update(1)
    return results


def _isolate(job, items, state, bar) -> list:
    """After a crash: each unfinished item in a fresh one-worker pool, so a crash names its item."""
    results = []
    for item in items:
        with _executor(1, state) as pool:
            try:
                results.append(pool.submit(_call, (job, item)).result())
            except BrokenProcessPool:
                results.append(WorkerCrash("the worker process died while converting this file "
                                           "(crash, signal or out of memory)"))
        bar.update(1)
    return results


def _run_in_pool(job, items, state, jobs, bar) -> list:
    results: list = [None] * len(items)
    done = [False] * len(items)
    pool = _executor(jobs, state)
    try:
        futures = [pool.submit(_call, (job, item)) for item in items]
        for index, future in enumerate(futures):
            try:
                results[index] = future.result()
                done[index] = True
                bar.update(1)
            except BrokenProcessPool:
                break
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    unfinished = [index for index in range(len(items)) if not done[index]]
    # Finished futures may still hold results after a crash elsewhere.
    for index in list(unfinished):
        future = futures[index]
        if future.done() and not future.cancelled() and future.exception() is None:
            results[index] = future.result()
            unfinished.remove(index)
            bar.update(1)
    for index, result in zip(unfinished, _isolate(job, [items[i] for i in unfinished], state, bar)):
        results[index] = result
    return results


class _NoProgress:
    def update(self, n) -> None:
        pass


@contextlib.contextmanager
def no_progress(total=None, label=None):
    """A progress factory that shows nothing (``progress(total, label)`` -> context with ``update``)."""
    yield _NoProgress()


def map_jobs(job: Callable, items: list, *, state, jobs: int, progress=no_progress, label: str = "") -> list:
    """``[job(state, item) for item in items]`` in ``jobs`` processes, in order, with a progress bar.

    A crashed worker's item gets a :class:`WorkerCrash` instead of a result.
    """
    if not items:
        return []
    with progress(len(items), label) as bar:
        if jobs <= 1:
            return _run_in_process(job, items, state, bar)
        return _run_in_pool(job, items, state, jobs, bar)
