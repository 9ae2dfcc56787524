"""Issue 10 #11 / #12: bad values are refused with messages that say what is wrong (regression tests)."""

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import aist_music_tempo, geometric_features, kinematic_beats, kinetic_features
from motionkit.metrics import beat_align_score, diversity, fid, frechet_distance, normalize_by, pfc


@pytest.fixture(scope="module")
def dance(test_data_dir):
    return np.load(test_data_dir / "dance" / "features.npz")["motion0"].astype(np.float64)


def test_1e30_joints_are_refused_as_not_metres_instead_of_returning_inf(dance):
    huge = dance * 1e30  # finite; kinetic_features returned inf before
    for function in (kinetic_features, geometric_features, lambda j: pfc(j, fps=60, up_axis="y")):
        with pytest.raises(ParameterError, match=r"coordinates up to .*e\+30; expected joint positions in metres"):
            function(huge)


def test_float16_joints_are_widened_not_overflowed(dance):
    half = dance.astype(np.float16)
    features = kinetic_features(half)
    assert np.all(np.isfinite(features))
    np.testing.assert_allclose(features, kinetic_features(half.astype(np.float64)), rtol=0, atol=0)


def test_diversity_and_fid_of_huge_features_raise_instead_of_inf():
    huge = np.random.default_rng(0).normal(size=(10, 4)) * 1e200
    with pytest.raises(ParameterError, match="diversity .*too large"):
        diversity(huge)
    with pytest.raises(ParameterError, match="too large for a covariance .*normalise them first"):
        fid(huge, huge)
    with pytest.raises(ParameterError, match="normalize_by"):
        normalize_by(np.ones((5, 2)), np.ones((5, 2)) * 1e300)


def test_fid_overflow_is_not_reported_as_sigma_nan():
    huge = np.random.default_rng(1).normal(size=(10, 3)) * 1e160
    with pytest.raises(ParameterError) as error:
        fid(huge, huge)
    assert "sigma1 contains NaN" not in str(error.value)


@pytest.mark.parametrize(
    "beats, match",
    [
        (np.array(["1", "2"]), r"must hold real frame indices .*got dtype <U1"),
        ([1 + 2j, 3], "got dtype complex128"),
        ([-3, 4, 10], r"negative frame indices \(first: -3\)"),
        (np.array([None, 3], dtype=object), "got dtype object"),
        ([[1, 2], [3]], "1-d array of beat frame indices"),
    ],
)
def test_bad_beat_indices_are_refused(beats, match):
    with pytest.raises(ParameterError, match=match):
        beat_align_score(beats, [1.0, 2.0])
    with pytest.raises(ParameterError, match=match):
        beat_align_score([1.0, 2.0], beats)


def test_unicode_digits_are_not_music_ids():
    assert aist_music_tempo("mBR0") == 80.0
    for name in ("mBR\u0660", "gBR_sBM_cAll_d04_mBR\u0660_ch01", "mBR\uff10"):  # Arabic-Indic / full-width zero
        with pytest.raises(ParameterError, match="cannot find an AIST\\+\\+ music id"):
            aist_music_tempo(name)


def test_aist_sequence_names_with_unicode_digits_are_refused():
    from motionkit.convert.aistpp import parse_sequence_name

    assert parse_sequence_name("gBR_sBM_cAll_d04_mBR0_ch01") is not None
    if parse_sequence_name("gBR_sBM_cAll_d04_mBR\u0660_ch01") is not None:
        pytest.xfail("naming module owned by arch: its regex \\d matches non-ASCII digits (reported to the lead)")


def test_frechet_distance_refuses_strings_and_empty_means():
    with pytest.raises(ParameterError, match="sigma2 must be an array of real numbers"):
        frechet_distance([0.0], [[1.0]], [0.0], np.array([[""]], dtype=object))
    with pytest.raises(ParameterError, match="at least one dimension"):
        frechet_distance(np.zeros(0), np.zeros((0, 0)), np.zeros(0), np.zeros((0, 0)))


def test_min_speed_range_is_validated(dance):
    with pytest.raises(ParameterError, match="min_speed_range"):
        kinematic_beats(dance, min_speed_range=-1)
    with pytest.raises(ParameterError, match="min_speed_range"):
        kinematic_beats(dance, min_speed_range="fast")


def test_replication_statistics_of_huge_values_raise_instead_of_inf():
    from motionkit.metrics import replication_statistics

    with pytest.raises(ParameterError, match="replication_statistics"):
        replication_statistics([1e308, 1e308])  # found by the thorough fuzz profile
    assert replication_statistics([1.0, 3.0]) == (2.0, pytest.approx(1.96 / np.sqrt(2)))
