"""Pins of motionkit.util's survivors (issue 25): hashing past the input size limit, the finite-feature
message, float32 inputs of valid_numeric.  Expectations: hashlib on the same bytes, the message format
of every validator, numpy's own dtypes."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.util import sha256_file, valid_feature_matrix, valid_numeric


def test_sha256_streams_files_larger_than_the_input_limit(tmp_path, monkeypatch):
    # The resume hash of a converter input must not be capped by MOTIONKIT_MAX_INPUT_BYTES (it streams).
    data = np.random.default_rng(0).bytes(4096)
    (tmp_path / "big.npz").write_bytes(data)
    monkeypatch.setenv("MOTIONKIT_MAX_INPUT_BYTES", "100")
    assert sha256_file(tmp_path / "big.npz") == hashlib.sha256(data).hexdigest()


def test_non_finite_features_are_named():
    features = np.zeros((3, 4))
    features[1, 2] = np.nan
    with pytest.raises(ParameterError) as error:
        valid_feature_matrix(features, name="generated features")
    assert str(error.value) == ("generated features contains NaN or inf values (1 entries, first at index (1, 2)); "
                                "expected finite numbers")


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64, np.int8, np.uint64])
def test_valid_numeric_keeps_every_real_dtype(dtype):
    array = np.arange(4).astype(dtype)
    assert valid_numeric(array, name="beats").dtype == dtype


def test_only_a_whole_music_token_after_the_name_is_the_generated_for_music():
    from motionkit.aist_names import music_id_of

    # FACT's {name}_{music} (and "-" / "_-" separators) name the music generated for ...
    assert music_id_of("gBR_sBM_cAll_d04_mBR0_ch01_mPO1") == "mPO1"
    assert music_id_of("gBR_sBM_cAll_d04_mBR0_ch01-_mPO1") == "mPO1"
    # ... a token that merely ends in a music id does not: the sequence's own music.
    assert music_id_of("gBR_sBM_cAll_d04_mBR0_ch01_XmPO1") == "mBR0"


def _pid_after(state, item):
    import os
    import time

    time.sleep(state)
    return os.getpid()


def _blas_threads(state, item):
    from threadpoolctl import threadpool_info

    return sorted({entry["num_threads"] for entry in threadpool_info()})


def test_a_pool_has_as_many_workers_as_jobs_asked():
    from motionkit.parallel import map_jobs

    # Six busy items, three jobs: three processes (not one per core, not one per item).
    assert len(set(map_jobs(_pid_after, list(range(6)), state=0.3, jobs=3))) == 3


def test_a_worker_that_outlives_the_watchdogs_first_look_keeps_running():
    from motionkit.parallel import WorkerCrash, map_jobs

    # The parent watchdog checks every second; a live parent must not be taken for a dead one.
    results = map_jobs(_pid_after, [0, 1], state=1.6, jobs=2)
    assert not any(isinstance(result, WorkerCrash) for result in results)


def test_pool_workers_limit_blas_to_one_thread_whatever_the_parent_uses():
    pytest.importorskip("threadpoolctl")
    from threadpoolctl import threadpool_info, threadpool_limits

    from motionkit.parallel import map_jobs

    if not threadpool_info():
        pytest.skip("no BLAS / OpenMP pool loaded")
    with threadpool_limits(2):  # the forked workers start from the parent's two threads
        assert map_jobs(_blas_threads, [0, 1], state=None, jobs=2) == [[1], [1]]
        assert map_jobs(_blas_threads, [0], state=None, jobs=1) == [[1]]


def test_the_progress_bar_gets_an_empty_label_by_default():
    import contextlib

    from motionkit.parallel import map_jobs

    calls = []

    class Bar:
        def update(self, n):
            pass

    @contextlib.contextmanager
    def progress(total, label):
        calls.append((total, label))
        yield Bar()

    map_jobs(_blas_threads, [0, 1], state=None, jobs=1, progress=progress)
    assert calls == [(2, "")]


def _logged_or_crash(log_path, item):
    import os
    import signal
    import time

    with open(log_path, "a") as log:
        log.write(f"{item}\n")
    if item == "crash":
        time.sleep(0.5)  # the other item is long finished by then
        os.kill(os.getpid(), signal.SIGKILL)
    return item.upper()


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="fork pools")
def test_results_finished_before_a_crash_are_kept_not_run_again(tmp_path):
    from motionkit.parallel import WorkerCrash, map_jobs

    log = tmp_path / "runs.txt"
    results = map_jobs(_logged_or_crash, ["crash", "fast"], state=str(log), jobs=2)
    assert isinstance(results[0], WorkerCrash) and results[1] == "FAST"
    # "crash" ran twice (the pool, then its own one-worker pool that names it); "fast" once.
    assert sorted(log.read_text().split()) == ["crash", "crash", "fast"]
