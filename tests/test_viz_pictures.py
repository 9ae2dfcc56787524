"""Pictures that are right: left/right and up/down on the drawn pixels, videos with the
motion's frames and the music's length, beat plots that show the scored beats."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("imageio_ffmpeg")

from motionkit.skeleton import HML_TARGET_OFFSETS, T2M_PARENTS  # noqa: E402
from motionkit.viz import draw_frame, motion_from_array, project_to_pixels, render_motion  # noqa: E402
from motionkit.viz.scene import CHAIN_COLOURS  # noqa: E402
from video_probe import probe  # noqa: E402

LEFT_FOOT, RIGHT_FOOT, HEAD, PELVIS = 10, 11, 15, 0


def rest_pose(yaw_degrees: float = 0.0) -> np.ndarray:
    """HumanML3D target skeleton at rest (facing +z, left = +x), feet on y = 0, turned about +y."""
    joints = np.zeros((22, 3))
    for j in range(1, 22):
        joints[j] = joints[T2M_PARENTS[j]] + HML_TARGET_OFFSETS[j]
    joints[:, 1] -= joints[:, 1].min()
    a = np.radians(yaw_degrees)
    rotation = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return joints @ rotation.T


def standing(frames: int = 2, yaw: float = 0.0) -> np.ndarray:
    pose = rest_pose(yaw)
    return np.repeat(pose[None], frames, axis=0) + np.linspace(0, 0.01, frames)[:, None, None]


def colour_mask(rgba: np.ndarray, colour: str) -> np.ndarray:
    from matplotlib.colors import to_rgb

    target = np.array(to_rgb(colour)) * 255
    return np.abs(rgba[..., :3].astype(float) - target).max(axis=-1) < 40


@pytest.mark.parametrize("yaw", [0.0, 70.0, -150.0])
def test_front_view_shows_the_left_foot_on_the_image_right_and_the_head_above_the_pelvis(yaw):
    joints = standing(yaw=yaw)
    for view, left_is_right in (("front", True), ("back", False)):
        scene = draw_frame([motion_from_array(joints)], 0, view=view, panel_pixels=320)
        pixels = project_to_pixels(scene, 0, joints[0, [LEFT_FOOT, RIGHT_FOOT, HEAD, PELVIS]])
        assert (pixels[0, 0] > pixels[1, 0]) == left_is_right, view
        assert pixels[2, 1] < pixels[3, 1] - 50  # image y grows downwards
        # The same on the drawn pixels: the left chains' blue lies on the side of the left foot.
        rgba = np.asarray(scene.canvas.buffer_rgba())
        blue_x = np.nonzero(colour_mask(rgba, CHAIN_COLOURS[1]))[1]
        red_x = np.nonzero(colour_mask(rgba, CHAIN_COLOURS[0]))[1]
        assert blue_x.size > 50 and red_x.size > 50
        assert (blue_x.mean() > red_x.mean()) == left_is_right, view


def test_projected_points_land_on_the_drawn_chain_pixels():
    joints = standing()
    scene = draw_frame([motion_from_array(joints)], 0, view="iso", panel_pixels=320)
    rgba = np.asarray(scene.canvas.buffer_rgba())
    knee = project_to_pixels(scene, 0, joints[0, [4]])[0].round().astype(int)  # left knee: blue chain
    patch = rgba[knee[1] - 3 : knee[1] + 4, knee[0] - 3 : knee[0] + 4]
    assert colour_mask(patch, CHAIN_COLOURS[1]).any()


def test_real_humanml3d_pose_is_upright_and_not_mirrored(humanml3d_dir):
    joints = np.load(humanml3d_dir / "new_joints" / "012314.npy")
    scene = draw_frame([motion_from_array(joints)], 0, view="front", panel_pixels=320)
    pixels = project_to_pixels(scene, 0, joints[0, [LEFT_FOOT, RIGHT_FOOT, HEAD, PELVIS]])
    assert pixels[0, 0] > pixels[1, 0]
    assert pixels[2, 1] < pixels[3, 1]


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_has_the_motions_frames_and_duration(tmp_path, suffix):
    joints = standing(frames=37)
    path = render_motion(motion_from_array(joints), tmp_path / f"clip{suffix}", fps=20, panel_pixels=160)
    frames, seconds = probe(path)
    assert frames == 37
    assert seconds == pytest.approx(37 / 20, abs=0.051)


def test_grid_runs_on_the_longest_clock(tmp_path):
    short, long = standing(frames=12), standing(frames=30, yaw=90)
    path = render_motion([motion_from_array(short), motion_from_array(long)], tmp_path / "grid.mp4", fps=30,
                         panel_pixels=160)
    assert probe(path) == (30, pytest.approx(1.0, abs=0.04))


def click_wav(path, seconds: float, click_at: float, rate: int = 22050) -> None:
    from scipy.io import wavfile

    audio = np.zeros(int(seconds * rate), dtype=np.float32)
    start = int(click_at * rate)
    audio[start : start + 200] = 0.9 * np.sin(np.arange(200) * 0.5)
    wavfile.write(str(path), rate, audio)


@pytest.mark.parametrize(
    "music_seconds, offset, expected_seconds, click_at",
    [(1.2, 0.0, 1.2, 0.5), (4.0, 0.0, 2.0, 0.5), (4.0, 1.5, 2.0, 1.5 + 0.5), (1.0, -0.5, 1.5, 0.2)],
)
def test_muxed_audio_has_the_music_length_and_offset(tmp_path, music_seconds, offset, expected_seconds, click_at):
    from motionkit.viz.video import AUDIO_RATE, decode_audio

    music = tmp_path / "music.wav"
    click_wav(music, music_seconds, click_at)
    path = render_motion(motion_from_array(standing(frames=40)), tmp_path / "clip.mp4", fps=20, panel_pixels=160,
                         music=music, music_offset=offset)
    audio = decode_audio(path)
    assert audio.shape[0] / AUDIO_RATE == pytest.approx(expected_seconds, abs=0.03)
    # The click of the music file at click_at sounds at click_at - offset in the video.
    assert np.argmax(np.abs(audio)) / AUDIO_RATE == pytest.approx(click_at - offset, abs=0.01)
    assert probe(path)[0] == 40


def test_beat_ticks_are_mixed_at_the_given_times(tmp_path):
    from motionkit.viz.video import AUDIO_RATE, decode_audio

    music = tmp_path / "silence.wav"
    click_wav(music, 2.0, 1.99)
    path = render_motion(motion_from_array(standing(frames=40)), tmp_path / "clip.mp4", fps=20, panel_pixels=160,
                         music=music, ticks=[0.25, 1.1])
    audio = np.abs(decode_audio(path))
    loud = np.flatnonzero(audio > 0.2) / AUDIO_RATE
    onsets = loud[np.concatenate([[True], np.diff(loud) > 0.1])]
    np.testing.assert_allclose(onsets[:2], [0.25, 1.1], atol=0.01)


def test_output_is_written_atomically_and_never_through_a_symlink(tmp_path):
    from motionkit import ParameterError

    target = tmp_path / "real.mp4"
    target.write_bytes(b"keep")
    link = tmp_path / "link.mp4"
    link.symlink_to(target)
    with pytest.raises(ParameterError, match="symbolic link"):
        render_motion(motion_from_array(standing(frames=4)), link, panel_pixels=160)
    assert target.read_bytes() == b"keep"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    with pytest.raises(ParameterError, match=r"\.mp4 or \.gif"):
        render_motion(motion_from_array(standing(frames=4)), tmp_path / "x.avi")


def test_bad_motion_arrays_are_refused_with_their_shape():
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=r"cannot draw shape \(5, 7\)"):
        motion_from_array(np.zeros((5, 7)))
    with pytest.raises(ParameterError, match="NaN or inf"):
        motion_from_array(np.full((5, 22, 3), np.nan))
    with pytest.raises(ParameterError, match="view must be one of"):
        draw_frame([motion_from_array(standing())], view="sideways")


@pytest.mark.parametrize("yaw", [0.0, 70.0, -150.0])
def test_front_camera_sits_where_the_body_faces_and_the_axes_map_is_a_rotation(yaw):
    from motionkit.viz.scene import to_axes

    # A mirror plus a camera behind the body would also put the left foot on the image right;
    # the determinant and the camera side rule that out.
    basis = to_axes(np.eye(3))
    assert np.linalg.det(basis) == pytest.approx(1.0)
    joints = standing(yaw=yaw)
    scene = draw_frame([motion_from_array(joints)], 0, view="front", panel_pixels=160)
    ax = scene.panels[0].ax
    elev, azim = np.radians(ax.elev), np.radians(ax.azim)
    camera = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    a = np.radians(yaw)
    forward = np.array([np.sin(a), 0.0, np.cos(a)])  # rest pose faces +z, turned by yaw about +y
    assert to_axes(forward) @ camera > 0.9
