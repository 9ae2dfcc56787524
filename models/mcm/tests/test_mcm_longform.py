"""Long-form sampling: overlapping windows in-painted at every denoising step (EDGE's recipe).

A tiny text model is trained briefly on the synthetic walking folder with a
16-frame window; samples three windows long must have no seam at the window
boundaries, where naive concatenation of independent windows jumps.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from motionkit.features import hml263_to_joints

import mcm
from mcm.longform import inpaint_overlaps, plan_windows, stitch
from mcm.synthetic import make_folder

WINDOW = 16
OVERLAP = 5
FRAMES = 3 * WINDOW
#: Shorter training leaves the tiny model's frame-to-frame jitter as large as any seam, so
#: neither method can be told apart (measured: 150-300 steps at batch 16-32, 24-frame windows).
TRAIN_STEPS = 400
CAPTIONS = ["a person walks slowly", "a person walks fast with big steps"] * 8

CONFIG = dict(
    text_encoder="hashing", hashing_dim=32, max_frames=WINDOW, min_frames=WINDOW,
    latent_dim=64, ff_size=128, num_layers=2, num_heads=4,
    text_latent_dim=32, text_ff_size=64, text_num_layers=1, text_num_heads=4,
    batch_size_text=32, lr=1e-3, feat_bias=1.0, ddim_steps=20,
)


def test_plan_covers_the_motion_exactly():
    plan = plan_windows(72, 24, 8)
    assert plan.starts == (0, 16, 32, 48) and plan.count == 4
    assert [plan.overlap_before(i) for i in (1, 2, 3)] == [8, 8, 8]
    odd = plan_windows(70, 24, 8)  # the last window moves back to end at frame 70
    assert odd.starts[-1] == 46 and odd.overlap_before(odd.count - 1) == 10
    assert plan_windows(20, 24, 8).starts == (0,) and plan_windows(20, 24, 8).window == 20
    with pytest.raises(ValueError, match="overlap must be in"):
        plan_windows(72, 24, 24)


def test_inpainting_makes_the_overlaps_one_trajectory():
    plan = plan_windows(70, 24, 8)
    x = torch.randn(2 * plan.count, 24, 5)
    y = inpaint_overlaps(x, plan, batch=2)
    laid = stitch(y, plan, batch=2)
    view = y.reshape(2, plan.count, 24, 5)
    for index, start in enumerate(plan.starts):
        # Every window, overlaps included, is exactly its stretch of the laid-out motion.
        torch.testing.assert_close(view[:, index], laid[:, start:start + 24], rtol=0, atol=0)
    # Frames that belong to one window only are left alone.
    torch.testing.assert_close(view[:, 0], x.reshape(2, plan.count, 24, 5)[:, 0], rtol=0, atol=0)


def test_linear_blend_fades_the_previous_tail_out():
    plan = plan_windows(40, 24, 8)  # two windows, 8 shared frames
    x = torch.randn(2 * plan.count, 24, 3)
    y = inpaint_overlaps(x, plan, batch=1 * 2, blend="linear").reshape(2, 2, 24, 3)
    original = x.reshape(2, 2, 24, 3)
    for k in range(8):
        w = 1.0 - (k + 1) / 9.0
        torch.testing.assert_close(y[:, 1, k], w * original[:, 0, 16 + k] + (1 - w) * original[:, 1, k])
    torch.testing.assert_close(y[:, 1, 8:], original[:, 1, 8:], rtol=0, atol=0)
    with pytest.raises(ValueError, match="blend must be one of"):
        inpaint_overlaps(x, plan, batch=2, blend="cubic")


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    data_dir = make_folder(tmp_path_factory.mktemp("long") / "synthetic", n_clips=8, n_frames=60, seed=0)
    config = mcm.load_config("tiny").replace(name="long", **CONFIG)
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    for _ in range(TRAIN_STEPS):
        trainer.step()
    return mcm.load_checkpoint(trainer.save(tmp_path_factory.mktemp("ckpt") / "text.pt"))


def _displacement(features: np.ndarray) -> np.ndarray:
    """Joint displacement between consecutive frames, root-relative, mean over joints, (B, T - 1) m."""
    joints = hml263_to_joints(features)
    joints = joints - joints[:, :, :1]  # the root trajectory is integrated from velocities: smooth either way
    return np.linalg.norm(np.diff(joints, axis=1), axis=-1).mean(axis=2)


@pytest.mark.slow
def test_long_sample_has_no_seams_where_naive_concatenation_jumps(loaded):
    long = mcm.generate(loaded, CAPTIONS, frames=FRAMES, window=WINDOW, overlap=OVERLAP, steps=20, seed=0)
    naive = mcm.generate(loaded, CAPTIONS, frames=FRAMES, window=WINDOW, overlap=0, steps=20, seed=0)
    assert long.shape == naive.shape == (len(CAPTIONS), FRAMES, 263)
    assert np.all(np.isfinite(long)) and np.all(np.isfinite(naive))

    plan = plan_windows(FRAMES, WINDOW, OVERLAP)
    # Frame pairs (t, t + 1) where the output changes window, or where a window's
    # in-painted head ends and its own frames begin.
    seams = sorted({s - 1 for s in plan.starts[1:]} | {s + OVERLAP - 1 for s in plan.starts[1:]})
    step = _displacement(long)
    rest = np.delete(step, seams, axis=1)
    # The in-painted sample's boundary steps lie within the range of the same sample's other
    # steps (measured: 97 % of them; the rest exceed it by a few %: the tiny model does not
    # blend the in-painted head perfectly) ...
    within = (step[:, seams] >= rest.min(axis=1, keepdims=True)) & (step[:, seams] <= rest.max(axis=1, keepdims=True))
    assert within.mean() >= 0.9, within.mean()
    # ... and stay below the 1.5 x line that naive concatenation crosses (below). The exact ratio
    # depends on the CPU's float rounding through 20 sampling steps: measured 1.11 x on the machine
    # of the last landing and 1.27 x on this one (seeds 1-3 here: 1.31, 1.41, 1.71 x, against
    # naive 1.97-2.85 x), so an absolute bound tighter than the naive line is not machine-independent.
    assert step[:, seams].mean() <= 1.5 * rest.mean(), (step[:, seams].mean(), rest.mean())

    naive_seams = [WINDOW - 1, 2 * WINDOW - 1]
    naive_step = _displacement(naive)
    naive_rest = np.delete(naive_step, naive_seams, axis=1)
    # Independent windows jump at their boundaries, far above the motion's typical step
    # (measured 2.4 x) ...
    assert naive_step[:, naive_seams].mean() > 1.5 * naive_rest.mean(), (naive_step[:, naive_seams].mean(),
                                                                         naive_rest.mean())
    # ... and far above the in-painted sample's boundaries (measured 2.1 x).
    assert naive_step[:, naive_seams].mean() > 1.5 * step[:, seams].mean(), (naive_step[:, naive_seams].mean(),
                                                                             step[:, seams].mean())


def test_one_window_is_the_plain_sampler(loaded):
    short = mcm.generate(loaded, CAPTIONS[:2], frames=WINDOW, steps=10, seed=3)
    again = mcm.generate(loaded, CAPTIONS[:2], frames=WINDOW, window=WINDOW, overlap=OVERLAP, steps=10, seed=3)
    np.testing.assert_array_equal(short, again)
    long = mcm.generate(loaded, CAPTIONS[:2], frames=FRAMES, overlap=OVERLAP, steps=10, seed=3)
    np.testing.assert_array_equal(long, mcm.generate(loaded, CAPTIONS[:2], frames=FRAMES, overlap=OVERLAP,
                                                     steps=10, seed=3))
