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
