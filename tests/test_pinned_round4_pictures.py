"""Pinned values of the pictures and the BVH export (issue 25): the chain colours of HumanML3D's
convention on the drawn pixels, the clock of the frame counter, the frame time of a 59.94 FPS file.

The expected values are written out here, never looked up in the module under test: the
colours are HumanML3D's ``plot_3d_motion`` convention (right chains red, left chains blue,
spine dark) as the RGB triples of motionkit's palette, the counter texts are worked out by hand,
and the frame times are ``1 / 59.94`` and ``1 / 29.97`` printed with 8 decimals.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from motionkit.export.bvh import bvh_text  # noqa: E402
from motionkit.body import SMPL_MALE_REST_JOINTS  # noqa: E402
from motionkit.skeleton import HML_TARGET_OFFSETS, T2M_PARENTS  # noqa: E402
from motionkit.viz import draw_frame, motion_from_array, project_to_pixels  # noqa: E402
from motionkit.viz.scene import build_scene  # noqa: E402

#: HumanML3D draws the right leg and arm red, the left ones blue, the spine black; the shades
#: motionkit draws them in (#d62728, #1f3fbf, #202020).
RIGHT_RED = (214, 39, 40)
LEFT_BLUE = (31, 63, 191)
SPINE_DARK = (32, 32, 32)


def rest_pose() -> np.ndarray:
    """The HumanML3D target skeleton at rest, feet on the floor, facing +z (its left is +x)."""
    joints = np.zeros((22, 3))
    for j in range(1, 22):
        joints[j] = joints[T2M_PARENTS[j]] + HML_TARGET_OFFSETS[j]
    joints[:, 1] -= joints[:, 1].min()
    return joints


@pytest.fixture(scope="module")
def front_scene():
    joints = np.repeat(rest_pose()[None], 2, axis=0)
    scene = draw_frame([motion_from_array(joints)], 0, view="front", panel_pixels=480)
    return scene, joints[0], np.asarray(scene.canvas.buffer_rgba())[..., :3].astype(int)


@pytest.mark.parametrize(("bone", "colour"), [
    ((5, 8), RIGHT_RED),    # right shin
    ((2, 5), RIGHT_RED),    # right thigh
    ((4, 7), LEFT_BLUE),    # left shin
    ((1, 4), LEFT_BLUE),    # left thigh
    ((19, 21), RIGHT_RED),  # right forearm
    ((18, 20), LEFT_BLUE),  # left forearm
    ((6, 9), SPINE_DARK),   # spine
])
def test_each_chain_is_drawn_in_the_colour_of_its_side(front_scene, bone, colour):
    scene, pose, rgb = front_scene
    middle = pose[list(bone)].mean(axis=0)
    x, y = project_to_pixels(scene, 0, middle[None])[0].round().astype(int)
    # The middle of a 3-4 pt line: the pixel and its 4-neighbours carry the line's own colour.
    patch = rgb[[y, y - 1, y + 1, y, y], [x, x, x, x - 1, x + 1]]
    assert np.abs(patch - np.array(colour)).max(axis=1).min() <= 2, patch


def test_right_and_left_chains_land_on_the_image_sides_of_the_front_view(front_scene):
    # Facing the camera, the dancer's right side is on the image left: red pixels left of the blue.
    _, _, rgb = front_scene
    red = np.abs(rgb - np.array(RIGHT_RED)).max(axis=-1) <= 2
    blue = np.abs(rgb - np.array(LEFT_BLUE)).max(axis=-1) <= 2
    assert red.sum() > 200 and blue.sum() > 200
    assert np.nonzero(red)[1].max() < np.nonzero(blue)[1].min()


@pytest.mark.parametrize(("fps", "frame", "text"), [
    (20.0, 0, "frame 1/10  0.00 s"),
    (20.0, 7, "frame 8/10  0.35 s"),
    (30.0, 9, "frame 10/10  0.30 s"),
    (59.94, 3, "frame 4/10  0.05 s"),
])
def test_the_counter_drawn_on_a_frame_says_its_time(fps, frame, text):
    joints = np.repeat(rest_pose()[None], 10, axis=0) + np.linspace(0, 0.1, 10)[:, None, None]
    scene = build_scene([motion_from_array(joints)], fps=fps, panel_pixels=160)
    scene.rgba(frame)
    assert scene.panels[0].counter.get_text() == text


def test_a_shorter_panel_holds_its_last_frame_on_the_shared_clock():
    long = np.repeat(rest_pose()[None], 12, axis=0)
    short = long[:5] + 0.2
    scene = build_scene([motion_from_array(long), motion_from_array(short)], fps=20.0, panel_pixels=160)
    scene.rgba(9)
    assert [panel.counter.get_text() for panel in scene.panels] == ["frame 10/12  0.45 s", "frame 5/5  0.45 s"]


@pytest.mark.parametrize(("fps", "line"), [
    (59.94, "Frame Time: 0.01668335"),
    (29.97, "Frame Time: 0.03336670"),
    (20.0, "Frame Time: 0.05000000"),
])
def test_bvh_frame_time_of_a_fractional_frame_rate(fps, line):
    text = bvh_text(np.zeros((3, 22, 3)), np.zeros((3, 3)), SMPL_MALE_REST_JOINTS, fps)
    assert line in text.splitlines()
