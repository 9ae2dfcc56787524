"""Property-based fuzzing of the public functions added since round 1 (issue 21): viz, fit_smpl, export, mcm.longform.

Property, as in ``tests/test_fuzz_api.py``: for arrays of any dtype, rank,
shape and values (NaN, inf, 1e30, empty, float16, object), each function
returns a result of its documented shape with finite numbers, or raises
:class:`motionkit.ParameterError` (``ValueError`` for :mod:`mcm`, whose
convention it is) -- never another exception, never NaN where a number is
documented, never a hang.  Strategies are those of ``test_fuzz_api``; the
drawing and fitting functions are slow (0.1-1 s a call), so their example
counts are small.  Profiles: ``ci`` (default) and ``thorough``.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from motionkit import ParameterError  # noqa: E402
from test_fuzz_api import _no_hang, arrays, motion_arrays  # noqa: E402


def _finite(array) -> bool:
    return bool(np.all(np.isfinite(np.asarray(array, dtype=np.float64))))


def _call(function, *args, **kwargs):
    """``function(...)``, or None when it raises ParameterError (the allowed refusal)."""
    with _no_hang(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return function(*args, **kwargs)
        except ParameterError:
            return None


@st.composite
def small_motions(draw, joints=(22, 24)):
    """Mostly plausible (T, J, 3) motions of a few frames, else anything (hostile values, shapes)."""
    if draw(st.booleans()):
        frames = draw(st.integers(2, 12))
        base = draw(hnp.arrays(np.float64, (frames, draw(st.sampled_from(joints)), 3), elements=st.floats(-1, 1)))
        return np.cumsum(base * 0.02, axis=0) + np.array([0.0, 1.0, 0.0])
    return draw(st.one_of(motion_arrays(joints=joints), arrays()))


# --------------------------------------------------------------------------- motionkit.viz


@settings(max_examples=30)
@given(array=st.one_of(small_motions(), motion_arrays(last=263), arrays()),
       fps=st.one_of(st.sampled_from([20.0, 60.0, 0.0, -1.0, np.nan, np.inf, 1e-300]), st.floats()),
       kind=st.sampled_from(["auto", "hml263", "joints", "other"]))
def test_motion_from_array(array, fps, kind):
    from motionkit.viz import motion_from_array

    motion = _call(motion_from_array, array, fps=fps, kind=kind)
    if motion is not None:
        assert motion.joints.ndim == 3 and motion.joints.shape[0] >= 2 and _finite(motion.joints)
        assert motion.contacts.shape == (motion.joints.shape[0], 4) and motion.contacts.dtype == bool


@settings(max_examples=30)
@given(points=st.one_of(small_motions(joints=(1, 17)), arrays()))
def test_valid_overlay(points):
    from motionkit.viz.motion_input import valid_overlay

    checked = _call(valid_overlay, points)
    if checked is not None:
        assert checked.ndim == 3 and checked.shape[2] == 3 and not np.any(np.isinf(checked))


@settings(max_examples=30)
@given(features=st.one_of(motion_arrays(last=263), arrays()), stats=st.booleans(), std=st.one_of(arrays(), st.none()))
def test_standardised_channels(features, stats, std):
    from motionkit.viz.features_plot import standardised_channels

    mean = np.zeros(263) if stats else None
    z = _call(standardised_channels, features, mean, std if stats else None)
    if z is not None:
        assert z.ndim == 2 and z.shape[1] == 263


@settings(max_examples=30)
@given(joints=small_motions(), variant=st.sampled_from(["bailando", "fact"]))
def test_speed_curve(joints, variant):
    from motionkit.viz.beats_plot import speed_curve

    curve = _call(speed_curve, joints, variant)
    if curve is not None:
        assert curve.ndim == 1 and _finite(curve)


@settings(max_examples=30)
@given(joints=small_motions(), beats=st.one_of(arrays(), hnp.arrays(np.float64, st.integers(0, 8),
                                                                     elements=st.floats(0, 200))),
       protocol=st.sampled_from(["bailando", "fact", "edge"]))
def test_beat_alignment(joints, beats, protocol):
    from motionkit.viz import beat_alignment

    alignment = _call(beat_alignment, joints, beats, protocol=protocol)
    if alignment is not None:  # NaN is the documented BAS without music beats
        assert np.isnan(alignment.bas) or 0.0 <= alignment.bas <= 1.0
        assert _finite(alignment.speed) and _finite(alignment.scores)


@settings(max_examples=6)  # a 3-D matplotlib scene costs ~0.5 s
@given(joints=small_motions(), frame=st.integers(-3, 20), view=st.sampled_from(["iso", "top", "side"]),
       points=st.one_of(arrays(), hnp.arrays(np.float64, (2, 3), elements=st.floats(-1e6, 1e6))))
def test_draw_frame_and_project(joints, frame, view, points):
    from motionkit.viz import draw_frame, motion_from_array, project_to_pixels

    motion = _call(motion_from_array, joints)
    if motion is None:
        return
    scene = _call(draw_frame, [motion], frame, view=view, panel_pixels=64)
    if scene is not None:
        pixels = _call(project_to_pixels, scene, 0, points)
        if pixels is not None:
            assert pixels.shape[-1] == 2 and _finite(pixels)


# --------------------------------------------------------------------------- motionkit.body.fit_smpl


@settings(max_examples=12)  # one solver evaluation costs ~0.1 s
@given(joints=small_motions(joints=(22,)),
       smoothness=st.one_of(st.sampled_from([0.0, 0.01, 1.0, -1.0, np.nan, np.inf]), st.floats()))
def test_fit_smpl(joints, smoothness):
    from motionkit.body import fit_smpl

    fit = _call(fit_smpl, joints, smoothness=smoothness, max_evaluations=1)
    if fit is not None:
        frames = len(joints)
        assert fit.poses.shape == (frames, 72) and fit.translation.shape == (frames, 3)
        assert _finite(fit.poses) and _finite(fit.translation) and _finite(fit.joint_error_mm)


# --------------------------------------------------------------------------- motionkit.export


@settings(max_examples=30)
@given(poses=st.one_of(small_motions(joints=(22, 24)), arrays()), trans=st.one_of(arrays(), st.none()),
       fps=st.one_of(st.sampled_from([20.0, 0.0, np.nan, np.inf, -5.0]), st.floats()))
def test_bvh_text(poses, trans, fps):
    from motionkit.body import SMPL_MALE_REST_JOINTS
    from motionkit.export.bvh import bvh_text

    poses = np.asarray(poses)
    if trans is None and poses.ndim >= 1:
        trans = np.zeros((poses.shape[0], 3))
    text = _call(bvh_text, poses, trans, SMPL_MALE_REST_JOINTS, fps)
    if text is not None:
        assert text.startswith("HIERARCHY") and "nan" not in text.lower() and "inf" not in text.lower()


@settings(max_examples=20)
@given(joints=st.one_of(small_motions(joints=(22, 24)), arrays()))
def test_skeleton_meshes(joints):
    from motionkit.export.mesh import skeleton_meshes

    meshes = _call(skeleton_meshes, joints)
    if meshes is not None:
        vertices, faces = meshes
        assert vertices.ndim == 3 and vertices.shape[0] == len(joints) and _finite(vertices)
        assert faces.ndim == 2 and faces.min() >= 0 and faces.max() < vertices.shape[1]


@settings(max_examples=30)
@given(poses=st.one_of(arrays(), hnp.arrays(np.float64, (3, 72), elements=st.floats(-4, 4))),
       trans=st.one_of(arrays(), hnp.arrays(np.float64, (3, 3), elements=st.floats(-2, 2))),
       fps=st.one_of(st.none(), st.floats()), suffix=st.sampled_from([".npz", ".pkl"]))
def test_smpl_params_round_trip(poses, trans, fps, suffix):
    from motionkit import MotionkitError
    from motionkit.export import SmplParams, load_smpl_params, save_smpl_params

    with tempfile.TemporaryDirectory() as folder, _no_hang(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = Path(folder) / f"params{suffix}"
        try:
            save_smpl_params(path, SmplParams(poses, trans, np.zeros(10), fps))
            loaded = load_smpl_params(path)
        except (MotionkitError, ValueError, TypeError):  # unsavable / refused input: both named errors
            return
    assert loaded.poses.shape[0] >= 1 and _finite(loaded.poses) and _finite(loaded.translation)
    assert loaded.fps is None or (np.isfinite(loaded.fps) and loaded.fps > 0)
    if suffix == ".npz":
        np.testing.assert_array_equal(loaded.poses, np.asarray(poses, dtype=np.float64))


# --------------------------------------------------------------------------- mcm.longform


@given(frames=st.integers(-3, 3000), window=st.integers(-2, 300), overlap=st.integers(-2, 300))
def test_plan_windows(frames, window, overlap):
    torch = pytest.importorskip("torch")  # noqa: F841 - mcm needs it
    from mcm.longform import plan_windows

    try:
        plan = plan_windows(frames, window, overlap)
    except ValueError:
        return
    starts = np.asarray(plan.starts)
    assert starts[0] == 0 and starts[-1] + plan.window == frames and np.all(np.diff(starts) > 0)
    assert plan.window <= max(window, 1) and all(plan.overlap_before(i) >= 0 for i in range(1, plan.count))


@settings(max_examples=30)
@given(frames=st.integers(1, 120), window=st.integers(1, 40), overlap=st.integers(0, 39), batch=st.integers(1, 3),
       blend=st.sampled_from(["copy", "linear", "other"]), data=st.data())
def test_inpaint_stitch_and_window_rows(frames, window, overlap, batch, blend, data):
    torch = pytest.importorskip("torch")
    from mcm.longform import inpaint_overlaps, plan_windows, stitch, window_rows

    try:
        plan = plan_windows(frames, window, overlap)
    except ValueError:
        return
    values = data.draw(hnp.arrays(np.float32, (batch * plan.count, plan.window, 2), elements=st.floats(-1e3, 1e3,
                                                                                                     width=32)))
    x = torch.from_numpy(values)
    try:
        painted = inpaint_overlaps(x, plan, batch, blend)
    except ValueError:
        assert blend == "other"
        return
    out = stitch(painted, plan, batch)
    assert painted.shape == x.shape and out.shape == (batch, frames, 2) and bool(torch.isfinite(out).all())
    rows = window_rows(np.arange(frames * 2.0).reshape(frames, 2), plan)
    assert rows.shape == (plan.count, plan.window, 2)
    np.testing.assert_array_equal(stitch(torch.from_numpy(np.tile(rows, (batch, 1, 1))), plan, batch)[0].numpy(),
                                  np.arange(frames * 2.0).reshape(frames, 2))
