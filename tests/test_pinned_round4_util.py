"""Pinned behaviour of the shared helpers (issue 25): AIST++ names, validators, the job pool.

Expected values are the AIST++ naming convention and tempo table written out, and messages /
results worked out by hand.
"""

from __future__ import annotations

import pytest

from motionkit.aist_names import music_id_of, music_tempo, parse_sequence_name


def test_sequence_name_fields_as_a_dict():
    assert parse_sequence_name("gBR_sBM_cAll_d04_mBR0_ch01").as_dict() == {
        "genre": "gBR", "situation": "sBM", "camera": "cAll", "dancer": "d04", "music_id": "mBR0",
        "choreography": "ch01"}


@pytest.mark.parametrize("value", [None, 5, 4.0, b"gBR_sBM_cAll_d04_mBR0_ch01", ["mBR0"]])
def test_names_that_are_not_strings_have_no_fields_and_no_tempo(value):
    assert parse_sequence_name(value) is None
    assert music_tempo(value) is None


@pytest.mark.parametrize(("name", "music_id"), [
    ("C:\\aist\\motions\\gBR_sBM_cAll_d04_mBR0_ch01.pkl", "mBR0"),   # a Windows path
    ("pred\\MgHO_sBM_cAll_d20_mHO3_ch04.npy", "mHO3"),
    ("a/b\\c/gJB_sBM_cAll_d08_mJB2_ch03.tar.gz", "mJB2"),
    ("a.b/gJB_sBM_cAll_d08_mJB2_ch03", "mJB2"),                      # a dot in a folder name
    ("mPO1.wav", "mPO1"),
    ("dir\\mPO1.beats.npy", "mPO1"),
])
def test_music_id_of_paths(name, music_id):
    assert music_id_of(name) == music_id


# -- motionkit.util validators: what each accepts, what it returns, and its exact message --------

import hashlib  # noqa: E402

import numpy as np  # noqa: E402

from motionkit import ParameterError  # noqa: E402
from motionkit.util import (  # noqa: E402
    as_random_source, sha256_file, valid_choice, valid_feature_matrix, valid_features, valid_finite, valid_fps,
    valid_int, valid_joints, valid_numeric, valid_positive,
)


def _message(call, *args, **kwargs) -> str:
    with pytest.raises(ParameterError) as error:
        call(*args, **kwargs)
    return str(error.value)


def test_valid_finite_counts_the_bad_entries_and_names_the_first():
    array = np.array([[1.0, 2.0, np.nan], [np.inf, 0.0, -np.inf]])
    assert _message(valid_finite, array, "x") == (
        "x contains NaN or inf values (3 entries, first at index (0, 2)); expected finite numbers")
    assert valid_finite(np.zeros(3), "x") is None


@pytest.mark.parametrize(("value", "dtype"), [
    (np.array([[[1, 2, 3]]], dtype=object), "object"), (np.ones((1, 1, 3), bool), "bool"),
    (np.ones((1, 1, 3), complex), "complex128"), (np.array([[["a", "b", "c"]]]), "<U1"),
])
def test_valid_joints_refuses_non_numbers(value, dtype):
    assert _message(valid_joints, value, name="pose") == f"pose must be a numeric array, got dtype {dtype}"
    assert _message(valid_features, value, name="f") == f"f must be a numeric array, got dtype {dtype}"
    assert _message(valid_numeric, value, name="b") == f"b must be a numeric array, got dtype {dtype}"
    if dtype != "<U1":
        assert _message(valid_feature_matrix, value.reshape(1, 3), name="m") == (
            f"m must be a numeric array, got dtype {dtype}")


@pytest.mark.parametrize(("shape", "batched", "message"), [
    ((5, 66), False, "joints must have shape (T, J, 3), got (5, 66): reshape flat joints with .reshape(T, 22, 3)"),
    ((5, 65), False, "joints must have shape (T, J, 3), got (5, 65)"),
    ((3, 5, 22), False, "joints must have shape (T, J, 3), got (3, 5, 22): did you transpose to (3, ..., ...)?"),
    ((4, 5, 2), False, "joints must have shape (T, J, 3), got (4, 5, 2)"),
    ((2, 5, 22, 3), False, "joints must have shape (T, J, 3), got (2, 5, 22, 3)"),
    ((5, 3), True, "joints must have shape (..., T, J, 3), got (5, 3): reshape flat joints with .reshape(T, 1, 3)"),
    ((5, 4), True, "joints must have shape (..., T, J, 3), got (5, 4)"),
    ((5, 66), True, "joints must have shape (..., T, J, 3), got (5, 66): reshape flat joints with .reshape(T, 22, 3)"),
    ((2, 5, 22, 4), True, "joints must have shape (..., T, J, 3), got (2, 5, 22, 4)"),
    ((6,), False, "joints must have shape (T, J, 3), got (6,)"),
])
def test_valid_joints_shape_messages(shape, batched, message):
    assert _message(valid_joints, np.zeros(shape), batched=batched) == message


def test_valid_joints_counts_and_dtypes():
    assert valid_joints(np.zeros((2, 3, 22, 3)), batched=True).shape == (2, 3, 22, 3)
    assert _message(valid_joints, np.zeros((5, 21, 3)), min_joints=22) == (
        "joints must have at least 22 joints, got shape (5, 21, 3)")
    assert valid_joints(np.zeros((5, 22, 3)), min_joints=22).shape == (5, 22, 3)
    assert _message(valid_joints, np.zeros((1, 22, 3)), min_frames=2, name="clip") == (
        "clip must have at least 2 frames, got shape (1, 22, 3)")
    assert _message(valid_joints, np.zeros((4, 1, 22, 3)), min_frames=2, batched=True) == (
        "joints must have at least 2 frames, got shape (4, 1, 22, 3)")
    assert _message(valid_joints, np.zeros((0, 1, 3))) == "joints must have at least 1 frames, got shape (0, 1, 3)"
    assert _message(valid_joints, np.zeros((1, 0, 3))) == "joints must have at least 1 joints, got shape (1, 0, 3)"
    assert valid_joints(np.zeros((2, 1, 3), np.int32)).dtype == np.float64
    assert valid_joints(np.zeros((2, 1, 3), np.float32)).dtype == np.float32
    assert valid_joints(np.zeros((2, 1, 3), np.float16)).dtype == np.float16
    np.testing.assert_array_equal(valid_joints([[[1, 2, 3]]]), [[[1.0, 2.0, 3.0]]])
    bad = np.zeros((2, 1, 3))
    bad[1, 0, 2] = np.nan
    assert _message(valid_joints, bad, name="j") == (
        "j contains NaN or inf values (1 entries, first at index (1, 0, 2)); expected finite numbers")


def test_valid_features_shapes_and_dtypes():
    assert valid_features(np.zeros((2, 4, 263))).shape == (2, 4, 263)
    assert valid_features(np.zeros((4, 263), np.int64)).dtype == np.float64
    assert valid_features(np.zeros((4, 263), np.float32)).dtype == np.float32
    assert valid_features(np.zeros((4, 7)), dim=7, batched=False).shape == (4, 7)
    assert _message(valid_features, np.zeros(263)) == "features must have shape (..., T, 263), got (263,)"
    assert _message(valid_features, np.zeros((4, 262))) == "features must have shape (..., T, 263), got (4, 262)"
    assert _message(valid_features, np.zeros((2, 4, 7)), dim=7, batched=False, name="x") == (
        "x must have shape (T, 7), got (2, 4, 7)")
    assert _message(valid_features, np.zeros((0, 263))) == "features has no frames (shape (0, 263))"
    assert _message(valid_features, np.zeros((3, 0, 263))) == "features has no frames (shape (3, 0, 263))"
    assert _message(valid_features, np.full((1, 263), np.inf)) == (
        "features contains NaN or inf values (263 entries, first at index (0, 0)); expected finite numbers")


def test_valid_feature_matrix():
    features = np.arange(6.0).reshape(3, 2)
    assert valid_feature_matrix(features) is features  # float64 input is returned, not copied
    as_float = valid_feature_matrix(np.arange(6, dtype=np.int32).reshape(3, 2))
    assert as_float.dtype == np.float64 and as_float.tolist() == [[0, 1], [2, 3], [4, 5]]
    assert valid_feature_matrix(np.zeros((3, 2), np.float32)).dtype == np.float64
    assert _message(valid_feature_matrix, np.zeros(3), name="gt") == (
        "gt must have shape (N, D) (one row per sample), got (3,)")
    assert _message(valid_feature_matrix, np.zeros((1, 2)), min_rows=2) == (
        "features must have at least 2 rows and 1 column, got shape (1, 2)")
    assert _message(valid_feature_matrix, np.zeros((0, 2))) == (
        "features must have at least 1 rows and 1 column, got shape (0, 2)")
    assert _message(valid_feature_matrix, np.zeros((2, 0))) == (
        "features must have at least 1 rows and 1 column, got shape (2, 0)")
    assert valid_feature_matrix(np.zeros((2, 1)), min_rows=2).shape == (2, 1)
    assert "NaN or inf" in _message(valid_feature_matrix, np.array([[np.nan]]))


@pytest.mark.parametrize("value", ["a", None, 0, -1.5, float("inf"), float("nan"), [1.0], "0"])
def test_valid_positive_refusals(value):
    assert _message(valid_positive, value, name="sigma") == f"sigma must be a positive number, got {value!r}"


def test_valid_positive_and_fps_return_floats():
    assert valid_positive("2.5", name="x") == 2.5 and type(valid_positive(np.int64(3), name="x")) is float
    assert valid_fps(29.97) == 29.97
    assert _message(valid_fps, 0) == "fps must be a positive number, got 0"
    assert _message(valid_fps, -1, name="rate") == "rate must be a positive number, got -1"


def test_valid_int():
    assert valid_int(np.int64(3), name="jobs") == 3 and type(valid_int(np.int64(3), name="jobs")) is int
    assert valid_int(0, name="n", minimum=0) == 0
    assert valid_int(None, name="n", allow_none=True) is None
    assert _message(valid_int, None, name="jobs") == "jobs must be an integer >= 1, got None"
    assert _message(valid_int, 0, name="jobs") == "jobs must be an integer >= 1, got 0"
    assert _message(valid_int, True, name="jobs") == "jobs must be an integer >= 1, got True"
    assert _message(valid_int, 2.0, name="jobs") == "jobs must be an integer >= 1, got 2.0"
    assert _message(valid_int, -1, name="n", minimum=0, allow_none=True) == (
        "n must be an integer >= 0 or None, got -1")
    assert _message(valid_int, "3", name="n", allow_none=True) == "n must be an integer >= 1 or None, got '3'"


def test_valid_choice_and_numeric():
    assert valid_choice("fact", ["bailando", "fact"], name="protocol") == "fact"
    assert _message(valid_choice, 1, (1, 2), name="k") == "k must be one of (1, 2), got 1"  # strings only
    assert _message(valid_choice, "x", ["a"], name="k") == "k must be one of ('a',), got 'x'"
    ints = np.arange(3)
    assert valid_numeric(ints, name="b") is ints
    np.testing.assert_array_equal(valid_numeric([1.5, 2.0], name="b"), [1.5, 2.0])
    assert valid_numeric([1.5], name="b").dtype == np.float64


def test_as_random_source():
    generator, state = np.random.default_rng(1), np.random.RandomState(1)
    assert as_random_source(generator) is generator and as_random_source(state) is state
    assert isinstance(as_random_source(None), np.random.Generator)
    for seed in (5, np.int64(5)):
        np.testing.assert_array_equal(as_random_source(seed).random(3), np.random.default_rng(5).random(3))
    for value in (True, 2.0, "5"):
        assert _message(as_random_source, value) == (
            "rng must be None, a numpy.random.Generator, a numpy.random.RandomState or an int seed, "
            f"got {value!r}")


def test_sha256_file_reads_past_the_first_block(tmp_path):
    data = np.random.default_rng(0).bytes(3 * 2**20 + 17)
    (tmp_path / "big").write_bytes(data)
    (tmp_path / "empty").write_bytes(b"")
    assert sha256_file(tmp_path / "big") == hashlib.sha256(data).hexdigest()
    assert sha256_file(str(tmp_path / "empty")) == hashlib.sha256(b"").hexdigest()


# -- motionkit.parallel.map_jobs: where each item runs, what its worker is, what a crash leaves --

import contextlib  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402

from motionkit import parallel  # noqa: E402
from motionkit.parallel import WorkerCrash, map_jobs  # noqa: E402

CRASH_MESSAGE = "the worker process died while converting this file (crash, signal or out of memory)"


def _worker_facts(state, item):
    """What the job sees: its state, its process, its BLAS threads, SIGINT, the watchdog."""
    from threadpoolctl import threadpool_info

    threads = {entry["num_threads"] for entry in threadpool_info()}
    watchdog = any(t.name == "motionkit-parent-watchdog" and t.daemon for t in threading.enumerate())
    return {"state": state, "item": item, "pid": os.getpid(), "blas": threads,
            "sigint_ignored": signal.getsignal(signal.SIGINT) == signal.SIG_IGN, "watchdog": watchdog}


def _crash_on(state, item):
    if item in state:
        os.kill(os.getpid(), signal.SIGKILL)
    return item * 10


class _Progress:
    def __init__(self):
        self.calls, self.updates = [], 0

    @contextlib.contextmanager
    def __call__(self, total, label):
        self.calls.append((total, label))
        yield self

    def update(self, n):
        self.updates += n


def test_no_items_no_progress_bar():
    progress = _Progress()
    assert map_jobs(_worker_facts, [], state=1, jobs=2, progress=progress) == []
    assert progress.calls == []


def test_one_job_runs_here_with_one_blas_thread_and_counts_every_item():
    progress = _Progress()
    facts = map_jobs(_worker_facts, ["a", "b", "c"], state={"s": 1}, jobs=1, progress=progress, label="clips")
    assert [f["item"] for f in facts] == ["a", "b", "c"] and all(f["state"] == {"s": 1} for f in facts)
    assert {f["pid"] for f in facts} == {os.getpid()} and all(f["blas"] <= {1} for f in facts)
    assert progress.calls == [(3, "clips")] and progress.updates == 3
    assert map_jobs(_worker_facts, ["z"], state=0, jobs=0)[0]["pid"] == os.getpid()  # jobs <= 1: in process


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork and PR_SET_PDEATHSIG")
def test_pool_workers_get_the_state_one_blas_thread_no_sigint_and_die_with_their_parent():
    progress = _Progress()
    facts = map_jobs(_worker_facts, list(range(6)), state="run", jobs=2, progress=progress, label="x")
    assert [f["item"] for f in facts] == list(range(6)) and {f["state"] for f in facts} == {"run"}
    assert os.getpid() not in {f["pid"] for f in facts} and len({f["pid"] for f in facts}) <= 2
    assert all(f["blas"] <= {1} and f["sigint_ignored"] and f["watchdog"] for f in facts)
    assert progress.calls == [(6, "x")] and progress.updates == 6


def _death_signal(state, item):
    import ctypes

    value = ctypes.c_int(-1)
    ctypes.CDLL(None).prctl(2, ctypes.byref(value), 0, 0, 0)  # PR_GET_PDEATHSIG
    return value.value


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")
def test_pool_workers_are_killed_when_their_parent_dies():
    assert map_jobs(_death_signal, [0, 1], state=None, jobs=2) == [int(signal.SIGKILL)] * 2


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("crashing", [{0}, {4}, {1, 3}])
def test_each_crashed_item_gets_a_worker_crash_and_the_others_their_results(crashing):
    progress = _Progress()
    results = map_jobs(_crash_on, list(range(5)), state=crashing, jobs=2, progress=progress)
    assert results == [WorkerCrash(CRASH_MESSAGE) if i in crashing else i * 10 for i in range(5)]
    assert progress.updates == 5


def test_default_jobs_is_re_exported():
    from motionkit.util import default_jobs

    assert parallel.default_jobs is default_jobs and "default_jobs" in parallel.__all__


# -- metrics/validation.real_array, features/bounds, skeleton.bone_lengths ----------------------

from motionkit.features.bounds import MAX_ABS_POSITION, valid_motion, valid_position_range  # noqa: E402
from motionkit.metrics.validation import real_array  # noqa: E402
from motionkit.skeleton import bone_lengths  # noqa: E402


def test_real_array_kinds_and_messages():
    for value in ([1, 2], np.arange(3, dtype=np.uint8), np.float32([0.5])):
        out = real_array(value, "x")
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, np.asarray(value, dtype=np.float64))
    assert real_array([True, False], "beats", allow_bool=True).tolist() == [1.0, 0.0]
    assert real_array(np.array([True]), "beats", allow_bool=True).dtype == np.float64
    for value, dtype in (([True, False], "bool"), ([1j], "complex128"), (["a"], "<U1"),
                         (np.array([1], dtype=object), "object"), (np.array(["2020-01-01"], "datetime64[D]"),
                                                                    "datetime64[D]")):
        assert _message(real_array, value, "beats") == f"beats must be an array of real numbers, got dtype {dtype}"
    message = _message(real_array, [[1, 2], [3]], "gt")
    assert message.startswith("gt must be a numeric array, got list (") and message.endswith(")")


def test_motion_bounds():
    assert valid_motion(np.zeros((1, 1, 3))).shape == (1, 1, 3)  # one frame is enough by default
    assert valid_motion(np.zeros((2, 1, 3), np.float32)).dtype == np.float32
    assert valid_motion(np.zeros((2, 1, 3), np.float16)).dtype == np.float64
    assert valid_motion(np.zeros((2, 1, 3), np.int16)).dtype == np.float64
    edge = np.full((2, 1, 3), MAX_ABS_POSITION)
    assert valid_motion(edge) is not None and MAX_ABS_POSITION == 1e5
    edge[1, 0, 2] = -np.nextafter(MAX_ABS_POSITION, np.inf)
    assert _message(valid_motion, edge, name="pose") == (
        "pose has coordinates up to 1e+05; expected joint positions in metres (|x| <= 100000)")
    assert _message(valid_position_range, np.full((1, 1, 3), 2.5e7)) == (
        "joints has coordinates up to 2.5e+07; expected joint positions in metres (|x| <= 100000)")
    assert _message(valid_motion, np.zeros((2, 5)), name="pose") == (
        "pose must have shape (T, J, 3), got (2, 5)")
    assert _message(valid_motion, np.zeros((1, 1, 3)), min_frames=2, min_joints=1) == (
        "joints must have at least 2 frames, got shape (1, 1, 3)")
    assert valid_position_range(np.zeros((0, 22, 3))).shape == (0, 22, 3)


def test_bone_lengths_of_numpy_and_torch_joints():
    parents = np.array([-1, 0, 1])
    ints = np.array([[[0, 0, 0], [3, 4, 0], [3, 4, 12]]])
    lengths = bone_lengths(ints, parents)
    assert lengths.dtype == np.float64 and lengths.tolist() == [[0.0, 5.0, 12.0]]
    # Small integer types are widened before the squares (int8: 100 * 100 would wrap around).
    assert bone_lengths(np.array([[[0, 0, 0], [100, 0, 0], [100, -100, 0]]], np.int8), parents).tolist() == [
        [0.0, 100.0, 100.0]]
    # float32 joints are measured in float32, the lengths returned as float64.
    joints32 = np.array([[[0.1, 0.2, 0.3], [0.7, -0.11, 1.3], [0.9, 0.4, -0.6]]], np.float32)
    bones32 = joints32[:, 1:] - joints32[:, :2]
    expected = np.concatenate([[[0.0]], np.sqrt(np.sum(bones32 * bones32, axis=-1))], axis=-1).astype(np.float64)
    out = bone_lengths(joints32, parents)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, expected)
    torch = pytest.importorskip("torch")
    tensor = torch.tensor(joints32)
    as_tensor = bone_lengths(tensor, parents)
    assert isinstance(as_tensor, torch.Tensor) and as_tensor.dtype == torch.float32
    np.testing.assert_array_equal(as_tensor.numpy(), expected.astype(np.float32))
