"""``motionkit render``, ``motionkit plot``, ``eval --format html`` and the demo's video and report."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("matplotlib")

from motionkit_cli.main import cli  # noqa: E402
from video_probe import probe  # noqa: E402


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture
def converted(tmp_path, humanml3d_dir):
    """A converted-folder layout holding the real HumanML3D motion and a caption."""
    root = tmp_path / "converted"
    (root / "new_joint_vecs").mkdir(parents=True)
    (root / "texts").mkdir()
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    np.save(root / "new_joint_vecs" / "012314.npy", features[:30])
    (root / "texts" / "012314.txt").write_text("a person walks forward and turns#a/DET#0.0#0.0\n")
    return root


def test_render_a_converted_clip_with_its_caption(converted, tmp_path):
    out = tmp_path / "clip.mp4"
    result = invoke("render", converted, "--id", "012314", "-o", out, "--size", "160", "--view", "front")
    assert result.exit_code == 0, result.output
    assert probe(out)[0] == 30
    again = invoke("render", converted, "--id", "012314", "-o", out)
    assert again.exit_code == 1 and "exists (use --overwrite to replace it)" in again.output


def test_caption_from_texts_is_the_panel_title(converted):
    from motionkit.viz import draw_frame, load_motion

    motion = load_motion(converted / "new_joint_vecs" / "012314.npy")
    assert motion.title == "a person walks forward and turns"
    assert draw_frame([motion]).panels[0].title.get_text() == motion.title


def test_render_ticks_at_the_kinematic_beats(converted, tmp_path):
    from scipy.io import wavfile

    from motionkit.features import kinematic_beats, resample
    from motionkit.viz import load_motion
    from motionkit.viz.video import AUDIO_RATE, decode_audio

    wavfile.write(str(tmp_path / "quiet.wav"), 22050, np.zeros(22050 * 2, np.float32))
    out = tmp_path / "ticks.mp4"
    features = converted / "new_joint_vecs" / "012314.npy"
    result = invoke("render", features, "-o", out, "--size", "128", "--music", tmp_path / "quiet.wav", "--ticks")
    assert result.exit_code == 0, result.output
    loud = np.flatnonzero(np.abs(decode_audio(out)) > 0.2) / AUDIO_RATE
    onsets = loud[np.concatenate([[True], np.diff(loud) > 0.1])]
    beats = kinematic_beats(resample(load_motion(features).joints, 20, 60), variant="bailando") / 60
    assert beats[beats < 1.5].size >= 1
    np.testing.assert_allclose(onsets, beats[beats < 1.5], atol=0.01)


def test_render_grid_filmstrip_and_refusals(converted, tmp_path, humanml3d_dir):
    features = converted / "new_joint_vecs" / "012314.npy"
    joints = tmp_path / "gt.npy"
    np.save(joints, np.load(humanml3d_dir / "new_joints" / "012314.npy")[:40])
    grid = tmp_path / "grid.gif"
    assert invoke("render", features, joints, "-o", grid, "--size", "128").exit_code == 0
    assert probe(grid)[0] == 40  # the longer motion sets the clock
    strip = tmp_path / "strip.png"
    assert invoke("render", features, "-o", strip, "--frames", "4", "--size", "128").exit_code == 0
    from matplotlib.image import imread

    height, width = imread(strip).shape[:2]
    assert width == 4 * 128 and 32 < height <= 128  # blank rows above the figure are cropped
    assert "also an input" in invoke("render", features, "-o", features, "--overwrite").output
    assert "name the clips" in invoke("render", converted, "-o", tmp_path / "x.mp4").output
    assert "--ticks are mixed" in invoke("render", features, "-o", tmp_path / "y.mp4", "--ticks").output


def test_plot_beats_and_features_commands(converted, tmp_path, humanml3d_dir):
    features = converted / "new_joint_vecs" / "012314.npy"
    beats = tmp_path / "music" / "012314.npy"
    beats.parent.mkdir()
    np.save(beats, np.arange(5.0, 90.0, 20.0))
    result = invoke("plot", "beats", features, "--music", beats.parent, "-o", tmp_path / "beats.png")
    assert result.exit_code == 0, result.output
    assert "BAS" in result.output and (tmp_path / "beats.png").stat().st_size > 1000
    result = invoke("plot", "features", features, "--stats", humanml3d_dir, "-o", tmp_path / "f.png")
    assert result.exit_code == 0, result.output
    missing = invoke("plot", "beats", features, "--music", tmp_path, "-o", tmp_path / "b2.png")
    # A library error: the console entry point prints it as one line (motionkit_cli.entry).
    assert missing.exit_code == 1 and "no music for '012314'" in missing.output


def test_eval_html_needs_out_and_writes_a_report(converted, tmp_path):
    beats = tmp_path / "music" / "012314.npy"
    beats.parent.mkdir()
    np.save(beats, np.arange(5.0, 90.0, 20.0))
    assert "give --out" in invoke("eval", "--pred", converted / "new_joint_vecs", "--format", "html").output
    out = tmp_path / "report.html"
    result = invoke("eval", "--pred", converted / "new_joint_vecs", "--music", beats.parent, "--format", "html",
                    "--out", out)
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert 'id="per-sequence"' in text and text.count("data:image/png;base64,") == 2


@pytest.mark.slow
def test_demo_ends_with_a_video_and_a_report(tmp_path):
    result = invoke("demo", "--workdir", tmp_path, "--sequences", "3", "--jobs", "1")
    assert result.exit_code == 0, result.output
    video, report = tmp_path / "demo.mp4", tmp_path / "report.html"
    assert f"watch: {video}" in result.output and f"report: {report}" in result.output
    frames, seconds = probe(video)
    assert frames == 120 and seconds == pytest.approx(6.0, abs=0.06)
    from motionkit.viz.video import audio_duration

    assert audio_duration(video) == pytest.approx(6.0, abs=0.03)
    text = report.read_text()
    assert text.count('class="filmstrip"') == 2 and text.count('class="beats"') == 2  # plots of the first two


def test_the_cli_and_the_package_import_without_matplotlib():
    import subprocess
    import sys

    code = ("import sys, motionkit, motionkit_cli.main; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'imageio_ffmpeg', 'librosa'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
