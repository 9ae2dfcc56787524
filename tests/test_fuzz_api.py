"""Property-based fuzzing of every public function of motionkit.features and motionkit.metrics (issue 10).

Property: for arrays of any dtype, rank, shape and values (NaN, inf, huge,
tiny, empty, non-contiguous, float16, nested lists), each function either
returns a finite result of its documented shape or raises
:class:`motionkit.ParameterError` -- never another exception, never a
non-finite result, never a hang.

The only non-finite results accepted are the documented "undefined" ones,
which come with a RuntimeWarning: the Bailando BAS without music beats and the
PFC of a clip whose root does not move (both NaN, as their references).

Profiles (registered in ``conftest.py``): ``ci`` (default, seconds; derandomised
so CI is reproducible) and ``thorough`` (``pytest --hypothesis-profile=thorough
tests/test_fuzz_api.py``, minutes, random).
"""

from __future__ import annotations

import signal
import warnings
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import motionkit.features as features  # noqa: E402
import motionkit.metrics as metrics  # noqa: E402
import motionkit.skeleton_spec as skeleton_spec  # noqa: E402
from motionkit import ParameterError  # noqa: E402
from motionkit.features.stillness import speed_range  # noqa: E402

SPECIAL_FLOATS = [np.nan, np.inf, -np.inf, 1e30, -1e30, 1e-300, 5e-324, 0.0, -0.0, 1e308, 65504.0]
DTYPES = [np.float64, np.float32, np.float16, np.int64, np.int8, np.uint8, np.bool_, np.complex128,
          np.dtype("O"), np.dtype("U3"), np.dtype("M8[s]")]
DIM_SIZES = [0, 1, 2, 3, 4, 5, 22, 24, 32, 263]


def _elements(dtype):
    dtype = np.dtype(dtype)
    if dtype.kind == "f":
        width = dtype.itemsize * 8
        with np.errstate(over="ignore", under="ignore"):
            special = st.sampled_from([float(np.asarray(v, dtype=dtype)) for v in SPECIAL_FLOATS])
        return st.one_of(st.floats(-2, 2, width=width), special, st.floats(width=width))
    if dtype.kind == "O":
        return st.one_of(st.floats(-2, 2), st.none(), st.text(max_size=2))
    return hnp.from_dtype(dtype)


@st.composite
def arrays(draw, shape=None):
    """Any dtype (mostly floats), rank and values; sometimes non-contiguous or a nested list."""
    dtype = draw(st.one_of(st.sampled_from(DTYPES[:3]), st.sampled_from(DTYPES)))
    if shape is None:
        shape = draw(st.lists(st.one_of(st.sampled_from(DIM_SIZES), st.integers(0, 8)), max_size=4).map(tuple))
    if int(np.prod(shape, dtype=np.int64)) > 20_000:
        shape = tuple(min(n, 3) for n in shape)
    array = draw(hnp.arrays(np.dtype(dtype), shape, elements=_elements(dtype), fill=_elements(dtype)))
    layout = draw(st.sampled_from(["plain", "plain", "strided", "fortran", "list"]))
    if layout == "strided" and array.ndim and array.shape[0] > 1:
        array = np.repeat(array, 2, axis=0)[::2]
    elif layout == "fortran":
        array = np.asfortranarray(array)
    elif layout == "list" and array.dtype.kind in "biuf":
        return array.tolist()
    return array


@st.composite
def motion_arrays(draw, last=3, joints=(1, 2, 5, 22, 24, 25)):
    """Joint-like ``(T, J, 3)`` arrays (or ``(T, 263)`` features) with hostile values, else any array."""
    frames = draw(st.integers(0, 70))
    shape = (frames, draw(st.sampled_from(joints)), 3) if last == 3 else (frames, last)
    realistic = draw(st.booleans())
    if realistic:  # a valid motion now and then, so the success path is fuzzed too
        base = draw(hnp.arrays(np.float64, shape, elements=st.floats(-2, 2)))
        return np.cumsum(base * 0.01, axis=0) if base.size else base
    return draw(st.one_of(arrays(shape=shape), arrays()))


@st.composite
def feature_sets(draw, dim=None, rows=None):
    rows = draw(st.integers(0, 40)) if rows is None else rows
    dim = draw(st.integers(0, 12)) if dim is None else dim
    realistic = draw(st.booleans())
    if realistic:
        return draw(hnp.arrays(np.float64, (rows, dim), elements=st.floats(-50, 50)))
    return draw(st.one_of(arrays(shape=(rows, dim)), arrays(shape=(rows, dim)), arrays()))


@st.composite
def feature_pairs(draw, same_rows=False):
    """Two feature sets of one dimension (paired row by row when ``same_rows``)."""
    dim = draw(st.integers(0, 12))
    rows = draw(st.integers(0, 40)) if same_rows else None
    return draw(feature_sets(dim=dim, rows=rows)), draw(feature_sets(dim=dim, rows=rows))


@dataclass
class Case:
    name: str
    strategy: st.SearchStrategy
    call: Callable
    check: Callable = field(default=lambda result, args: None)
    owner_xfail: str = ""  # known failures in another helper's module (reported to the lead)
    undefined_nan: bool = False
    views: bool = False  # the result is views of the input: its values are the input's, finite or not


def _splits_back(result, args):
    """The named groups hold exactly the input's channels (``HML263_LAYOUT`` order)."""
    features_in = np.asarray(args[0])
    lead = features_in.shape[:-1]
    joined = np.concatenate([result[name].reshape(lead + (group.stop - group.start,))
                             for name, group in features.HML263_LAYOUT.items()], axis=-1)
    np.testing.assert_array_equal(joined, features_in)


def _shape_is(expected):
    def check(result, args):
        assert np.shape(result) == expected(args), (np.shape(result), expected(args))

    return check


def _is_float(result, args):
    assert isinstance(result, float)


def _one_d_int(result, args):
    assert result.ndim == 1 and result.dtype == np.int64


def _joint_count(args):
    return np.asarray(args[0]).shape[1]


TWO = st.tuples
CASES = [
    Case("kinetic_features", TWO(motion_arrays()), lambda x: features.kinetic_features(x),
         _shape_is(lambda a: (3 * _joint_count(a),))),
    Case("kinetic_features corrected", TWO(motion_arrays()),
         lambda x: features.kinetic_features(x, variant="corrected", fps=30), _shape_is(lambda a: (3 * _joint_count(a),))),
    Case("geometric_features", TWO(motion_arrays(joints=(21, 22, 24, 25))), lambda x: features.geometric_features(x),
         _shape_is(lambda a: (32,))),
    Case("kinematic_beats", TWO(motion_arrays()), lambda x: features.kinematic_beats(x), _one_d_int),
    Case("kinematic_beats fact", TWO(motion_arrays()), lambda x: features.kinematic_beats(x, variant="fact"),
         _one_d_int),
    Case("speed_range", TWO(motion_arrays()), lambda x: speed_range(x), _is_float),
    Case("aist_music_tempo", TWO(st.one_of(st.text(max_size=30), st.sampled_from(["mBR0", "mHO5", "mBR٠", "mXX1",
         "gBR_sBM_cAll_d04_mBR0_ch01", "mBR"]))), lambda s: features.aist_music_tempo(s), _is_float),
    Case("resample", TWO(st.one_of(motion_arrays(), arrays())), lambda x: features.resample(x, 20, 60)),
    Case("resampled_length", TWO(st.one_of(st.integers(-5, 10**6), st.floats(allow_nan=True))),
         lambda n: features.resampled_length(n, 20, 60)),
    Case("joints_to_hml263", TWO(motion_arrays(joints=(22,))), lambda x: features.joints_to_hml263(x)),
    Case("hml263_to_joints", TWO(motion_arrays(last=263)), lambda x: features.hml263_to_joints(x)),
    Case("recover_root", TWO(motion_arrays(last=263)), lambda x: features.recover_root(x)),
    Case("canonical_positions", TWO(motion_arrays(joints=(22,))), lambda x: features.canonical_positions(x)),
    Case("foot_contacts", TWO(motion_arrays(joints=(22,))), lambda x: features.foot_contacts(x)),
    Case("mean_std", TWO(motion_arrays(last=263)), lambda x: features.mean_std([x])),
    Case("split_hml263", TWO(motion_arrays(last=263)), lambda x: features.split_hml263(x), _splits_back, views=True),
    # Issue 23: the same recipe on other skeletons (body + hands 623, KIT-ML 251).
    Case("joints_to_features", TWO(motion_arrays(joints=(52,))),
         lambda x: features.joints_to_features(x, skeleton_spec.BODY_HANDS52)),
    Case("features_to_joints", TWO(motion_arrays(last=623)),
         lambda x: features.features_to_joints(x, skeleton_spec.BODY_HANDS52)),
    Case("split_features", TWO(motion_arrays(last=251)),
         lambda x: features.split_features(x, skeleton_spec.KIT21), views=True),
    Case("body_channels", TWO(st.one_of(st.integers(-5, 60), st.floats(allow_nan=True))),
         lambda n: features.body_channels(skeleton_spec.BODY_HANDS52, n)),
    Case("fid", feature_pairs(), lambda a, b: metrics.fid(a, b), _is_float),
    Case("frechet_distance", TWO(arrays(), arrays(), arrays(), arrays()),
         lambda m1, s1, m2, s2: metrics.frechet_distance(m1, s1, m2, s2), _is_float),
    Case("normalize_by", feature_pairs(), lambda a, b: metrics.normalize_by(a, b),
         lambda r, a: [np.testing.assert_equal(np.shape(x), np.shape(y)) for x, y in zip(r, a)]),
    Case("diversity", TWO(feature_sets()), lambda a: metrics.diversity(a), _is_float),
    Case("diversity sampled", TWO(feature_sets(), st.integers(-1, 50)),
         lambda a, k: metrics.diversity(a, n_pairs=k, rng=0), _is_float),
    Case("beat_align_score", TWO(arrays(), arrays()), lambda a, b: metrics.beat_align_score(a, b), _is_float,
         undefined_nan=True),
    Case("beat_align_score fact", TWO(arrays(), arrays()),
         lambda a, b: metrics.beat_align_score(a, b, variant="fact"), _is_float),
    Case("pfc", TWO(motion_arrays(joints=(22, 24, 25))), lambda x: metrics.pfc(x, fps=30, up_axis="y"), _is_float,
         undefined_nan=True),
    Case("r_precision", feature_pairs(same_rows=True),
         lambda a, b: metrics.r_precision(a, b, batch_size=4, top_k=3), _shape_is(lambda a: (3,))),
    Case("matching_score", feature_pairs(same_rows=True), lambda a, b: metrics.matching_score(a, b), _is_float),
    Case("multimodality", TWO(arrays()), lambda a: metrics.multimodality(a), _is_float),
    Case("multimodality sampled", TWO(arrays(), st.integers(-1, 5)),
         lambda a, k: metrics.multimodality(a, n_pairs=k, rng=0), _is_float),
    Case("replication_statistics", TWO(arrays()), lambda a: metrics.replication_statistics(a)),
    Case("replicate", TWO(st.integers(-2, 5), st.one_of(st.floats(allow_nan=True), arrays())),
         lambda n, value: metrics.replicate(lambda rng: value, n=n)),
    # co-speech (issue 24)
    Case("speech_motion_beats", TWO(motion_arrays(joints=(2, 22, 25))), lambda x: metrics.speech_motion_beats(x),
         lambda result, args: [_one_d_int(beats, args) for beats in result]),
    Case("beat_consistency", TWO(arrays(), st.lists(arrays(), max_size=3)),
         lambda onsets, beats: metrics.beat_consistency(onsets, beats), _is_float, undefined_nan=True),
    Case("l1_diversity", TWO(st.lists(motion_arrays(), max_size=3)), lambda clips: metrics.l1_diversity(clips),
         _is_float),
    Case("srgr_rate", TWO(motion_arrays(), motion_arrays(), st.one_of(st.none(), arrays())),
         lambda p, g, w: metrics.srgr_rate(p, g, semantic=w), _is_float),
    Case("srgr", TWO(st.lists(motion_arrays(), max_size=2), st.lists(motion_arrays(), max_size=2)),
         lambda p, g: metrics.srgr(p, g), _is_float),
    Case("face_mse", TWO(st.lists(arrays(), max_size=2), st.lists(arrays(), max_size=2)),
         lambda p, g: metrics.face_mse(p, g), _is_float),
    Case("face_lvd", TWO(st.lists(arrays(), max_size=2), st.lists(arrays(), max_size=2)),
         lambda p, g: metrics.face_lvd(p, g), _is_float),
    Case("fgd", feature_pairs(), lambda a, b: metrics.fgd(a, b), _is_float),
]


def _all_finite(result) -> bool:
    if isinstance(result, dict):
        return all(_all_finite(v) for v in result.values())
    if isinstance(result, (tuple, list)):
        return all(_all_finite(v) for v in result)
    return bool(np.all(np.isfinite(np.asarray(result, dtype=np.complex128))))


class _Hang(Exception):
    pass


class _no_hang:
    """Fail an example whose call runs for more than ``seconds`` (SIGALRM; the suite runs on POSIX)."""

    def __init__(self, seconds=60):
        self.seconds = seconds

    def __enter__(self):
        def fire(*_):
            raise _Hang(f"a call ran for more than {self.seconds} s")

        self.previous = signal.signal(signal.SIGALRM, fire)
        signal.alarm(self.seconds)

    def __exit__(self, *exc):
        signal.alarm(0)
        signal.signal(signal.SIGALRM, self.previous)


def _params():
    for case in CASES:
        marks = [pytest.mark.xfail(reason=f"owned by {case.owner_xfail}; failures reported to the lead",
                                   strict=False)] if case.owner_xfail else []
        yield pytest.param(case, id=case.name, marks=marks)


@pytest.mark.parametrize("case", list(_params()))
@given(data=st.data())
def test_public_function_gives_finite_result_or_parameter_error(case, data):
    args = data.draw(case.strategy, label="args")
    with _no_hang(), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = case.call(*args)
        except ParameterError:
            return
    if case.undefined_nan and isinstance(result, float) and np.isnan(result):
        assert any(issubclass(w.category, RuntimeWarning) for w in caught), "NaN without a warning"
        return
    assert case.views or _all_finite(result), f"non-finite result {result!r}"
    case.check(result, args)


@settings(max_examples=6)  # librosa's beat tracker takes ~0.3 s a call
@given(audio=st.one_of(arrays(), hnp.arrays(np.float32, st.integers(0, 3000), elements=st.floats(-1, 1, width=32))))
def test_music_beats_gives_frames_or_parameter_error(audio):
    with _no_hang(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            beats = features.music_beats(audio, sr=22050, fps=60)
        except ParameterError:
            return
    assert beats.ndim == 1 and beats.dtype == np.int64 and np.all(beats >= 0)


def test_every_public_function_is_fuzzed():
    import inspect

    def public_functions(module, names):
        return {name for name in names if not name.startswith("_") and inspect.isfunction(getattr(module, name))}

    public = public_functions(features, features.__all__) | public_functions(metrics, dir(metrics))
    fuzzed = {case.name.split()[0] for case in CASES} | {"music_beats"}
    assert public - fuzzed == set()
