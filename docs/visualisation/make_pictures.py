"""Make the pictures of docs/visualisation.md from the real samples beside the checkout.

Usage::

    python docs/visualisation/make_pictures.py [--data ../shared/data] [--out docs/visualisation]

Needs the two AIST++ fits (``aistpp/``) and the HumanML3D sample (``humanml3d/``);
Chromium (optional) for the report screenshot.  Every PNG is palette-quantised to
stay small.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image

from motionkit.body.kinematics import smpl_joints
from motionkit.body.safe_pickle import safe_load_pickle
from motionkit.evaluation.dance import evaluate_dance
from motionkit.features import aist_music_tempo, resample
from motionkit.viz import beat_alignment, draw_frame, load_motion, motion_from_array, plot_beats, plot_features
from motionkit.viz.beats_plot import beats_of_music_file
from motionkit.viz.html_report import write_html_report
from motionkit.viz.motion_input import read_keypoints
from motionkit.viz.render import render_filmstrip

AIST_CLIPS = ("gBR_sBM_cAll_d04_mBR2_ch08", "gJS_sBM_cAll_d03_mJS2_ch07")


def save_small(rgba_or_path, out: Path, width: int | None = None) -> None:
    image = Image.open(rgba_or_path) if isinstance(rgba_or_path, (str, Path)) else Image.fromarray(rgba_or_path)
    image = image.convert("RGB")
    if width is not None and image.width > width:
        image = image.resize((width, round(image.height * width / image.width)), Image.LANCZOS)
    image.quantize(colors=96, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)
    print(f"{out}: {out.stat().st_size / 1024:.0f} kB")


def aist_joints(aist: Path, clip: str):
    data = safe_load_pickle((aist / "motions" / f"{clip}.pkl").read_bytes())
    scaling = float(np.asarray(data["smpl_scaling"]).ravel()[0])
    joints = smpl_joints(np.asarray(data["smpl_poses"], float), translation=np.asarray(data["smpl_trans"], float) / scaling)
    keypoints = read_keypoints(aist / "keypoints3d" / f"{clip}.pkl", scale=1.0 / scaling)
    return joints, keypoints


def click_track(path: Path, bpm: float, seconds: float, rate: int = 22050) -> None:
    from scipy.io import wavfile

    audio = np.zeros(int(seconds * rate), np.float32)
    t = np.arange(int(0.03 * rate)) / rate
    click = (0.8 * np.sin(2 * np.pi * 1000 * t) * np.exp(-t / 0.01)).astype(np.float32)
    for start in np.arange(0.25, seconds - 0.05, 60.0 / bpm):
        i = int(start * rate)
        audio[i : i + click.size] += click[: audio.size - i]
    wavfile.write(str(path), rate, audio)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=str(Path(__file__).resolve().parents[3] / "shared" / "data"))
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent))
    args = parser.parse_args()
    data, out = Path(args.data), Path(args.out)
    aist, hml = data / "aistpp", data / "humanml3d"

    # 1. The converted AIST++ skeleton with the triangulated COCO keypoints over it (60 FPS).
    joints, keypoints = aist_joints(aist, AIST_CLIPS[1])
    dancer = motion_from_array(joints, fps=60, title=f"{AIST_CLIPS[1]}: SMPL FK (lines) + keypoints3d (x)",
                               overlay=keypoints)
    save_small(render_filmstrip(dancer, None, count=4, fps=60, view="front", panel_pixels=256),
               out / "aistpp_overlay.png")
    # 2. HumanML3D's real motion as a filmstrip, and one frame of a two-panel grid.
    walk = load_motion(hml / "new_joint_vecs" / "012314.npy")
    save_small(render_filmstrip(walk, None, count=6, view="iso", panel_pixels=208), out / "humanml3d_filmstrip.png")
    dances = [motion_from_array(resample(aist_joints(aist, c)[0], 60, 20), title=c) for c in AIST_CLIPS]
    grid = draw_frame(dances, 96, view="iso", panel_pixels=368)
    save_small(np.asarray(grid.canvas.buffer_rgba()), out / "grid_frame.png")
    # 3. Beat plot: the real break dance against a click track at its AIST++ tempo (mBR2 = 100 BPM).
    tmp = Path(tempfile.mkdtemp(prefix="motionkit-docs-"))
    (tmp / "music").mkdir()
    (tmp / "pred").mkdir()
    click_track(tmp / "music" / "mBR2.wav", aist_music_tempo("mBR2"), 10.0)
    break_joints = aist_joints(aist, AIST_CLIPS[0])[0]
    beats = beats_of_music_file(tmp / "music" / "mBR2.wav")
    figure = plot_beats(beat_alignment(break_joints, beats), title=f"{AIST_CLIPS[0]} vs 100-BPM clicks", width=10)
    figure.savefig(tmp / "beats.png", dpi=80)
    save_small(tmp / "beats.png", out / "beats.png")
    # 4. The 263 channels of the HumanML3D sample against the dataset statistics.
    figure = plot_features(np.load(hml / "new_joint_vecs" / "012314.npy"), mean=np.load(hml / "Mean.npy"),
                           std=np.load(hml / "Std.npy"), title="012314")
    figure.savefig(tmp / "features.png", dpi=70)
    save_small(tmp / "features.png", out / "features.png")
    # 5. The HTML report of the two real dances (20 FPS joints) against the click track, in Chromium.
    for clip in AIST_CLIPS:
        np.save(tmp / "pred" / f"{clip}.npy", resample(aist_joints(aist, clip)[0], 60, 20).astype(np.float32))
    click_track(tmp / "music" / "mJS2.wav", aist_music_tempo("mJS2"), 10.0)
    result = evaluate_dance(tmp / "pred", music_dir=tmp / "music", metrics=["bas", "pfc"])
    report = write_html_report(tmp / "report.html", result, pred_dir=tmp / "pred", music_dir=tmp / "music")
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser:
        with tempfile.TemporaryDirectory() as profile:
            subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                            "--disable-background-networking", "--disable-component-update", "--disable-sync",
                            f"--user-data-dir={profile}", f"--screenshot={tmp / 'report.png'}",
                            "--window-size=1280,1500", f"file://{report}"], check=True, capture_output=True)
        save_small(tmp / "report.png", out / "report_screenshot.png", width=900)
    print(f"report: {report}")


if __name__ == "__main__":
    main()
