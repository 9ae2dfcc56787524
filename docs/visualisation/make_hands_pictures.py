"""Make the two body + hands pictures of docs/representation.md (issue 23).

Usage::

    python docs/visualisation/make_hands_pictures.py [--data ../shared/data] [--out docs/visualisation]

1. ``body_hands_features.png``: ``motionkit plot features`` of the 623 body + hands
   channels of the real HumanML3D ``joints/000021.npy`` (SMPL-H, 52 joints).
2. ``beat2_hands_frame.png``: a BEAT2-layout clip (SMPL-X ``poses`` (T, 165), 30 FPS)
   converted with ``motionkit convert beat --hands`` and drawn by ``motionkit render``
   from its ``new_joint_vecs_hands/`` (fingers drawn).  No SMPL-X model is public, so
   the model file is synthetic: the rest joints of the test SMPL-H model
   (``tests/data/humanml3d_build/.../male/model.npz``, fingers spread in a T-pose) in
   SMPL-X order (jaw and eyes added at the head); the clip waves both arms and
   curls the fingers of the right hand.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
SMPLH_TEST_MODEL = REPO / "tests" / "data" / "humanml3d_build" / "inputs" / "body_models" / "male" / "model.npz"
CLIP = "2_scott_0_1_1"


def save_small(rgba_or_path, out: Path) -> None:
    image = Image.open(rgba_or_path) if isinstance(rgba_or_path, (str, Path)) else Image.fromarray(rgba_or_path)
    image.convert("RGB").quantize(colors=96, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)
    print(f"{out}: {out.stat().st_size / 1024:.0f} kB")


def smplx_model(path: Path) -> None:
    """A 55-joint SMPL-X-layout model file whose rest joints are the SMPL-H test model's (plus jaw, eyes)."""
    with np.load(SMPLH_TEST_MODEL) as archive:
        rest = archive["J_regressor"] @ archive["v_template"]
    head = rest[15]
    face = np.stack([head + (0, -0.02, 0.05), head + (0.03, 0.03, 0.08), head + (-0.03, 0.03, 0.08)])
    joints = np.concatenate([rest[:22], face, rest[22:52]])
    parents = np.array(list(range(-1, 0)) + [0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
                       + [15, 15, 15] + [p + 3 if p >= 22 else p for p in _smplh_hand_parents()])
    np.savez(path, v_template=joints, J_regressor=np.eye(55), shapedirs=np.zeros((55, 3, 10)),
             kintree_table=np.stack([np.where(parents < 0, 4294967295, parents), np.arange(55)]).astype(np.int64))


def _smplh_hand_parents() -> list:
    return [p for wrist in (20, 21) for base in range(5)
            for p in (wrist, 22 + 15 * (wrist - 20) + 3 * base, 23 + 15 * (wrist - 20) + 3 * base)]


def beat_clip(root: Path, frames: int = 90) -> None:
    """A waving, finger-curling SMPL-X clip in BEAT2's npz layout, with its transcript."""
    t = np.arange(frames) / 30.0
    poses = np.zeros((frames, 55, 3))
    poses[:, 16, 2] = -0.9 + 0.3 * np.sin(2 * np.pi * 0.8 * t)   # left shoulder: arm half down and waving
    poses[:, 17, 2] = 0.9 - 0.3 * np.sin(2 * np.pi * 0.8 * t)    # right shoulder
    poses[:, 19, 1] = 1.4                                          # right elbow bent forward
    poses[:, 18, 1] = -0.8
    curl = 0.7 + 0.6 * np.sin(2 * np.pi * 1.2 * t)
    for finger in range(5):                                        # right fingers curl and open
        for segment in range(3):
            poses[:, 40 + 3 * finger + segment, 2] = curl * (0.5 if finger == 4 else 1.0)
    for segment in range(15):                                      # left fingers half closed
        poses[:, 25 + segment, 2] = -0.5
    (root / "smplxflame_30").mkdir(parents=True)
    (root / "textgrid").mkdir()
    np.savez(root / "smplxflame_30" / f"{CLIP}.npz", poses=poses.reshape(frames, 165),
             trans=np.tile([0.0, 0.95, 0.0], (frames, 1)), betas=np.zeros(10), mocap_frame_rate=np.array(30))
    (root / "textgrid" / f"{CLIP}.TextGrid").write_text(
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 3\ntiers? <exists>\nsize = 1\n'
        'item []:\n    item [1]:\n        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n'
        '        xmax = 3\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n'
        '            xmax = 3\n            text = "hello"\n')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "visualisation")
    args = parser.parse_args()
    from motionkit.features import joints_to_features
    from motionkit.skeleton_spec import BODY_HANDS52
    from motionkit.viz import draw_frame, load_motion, plot_features

    features = joints_to_features(np.load(args.data / "humanml3d" / "joints" / "000021.npy"), BODY_HANDS52)
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        plot_features(features, title="000021 (body + hands)").savefig(scratch / "f.png")
        save_small(scratch / "f.png", args.out / "body_hands_features.png")
        smplx_model(scratch / "SMPLX_NEUTRAL_2020.npz")
        beat_clip(scratch / "beat")
        subprocess.run([sys.executable, "-m", "motionkit_cli.main", "convert", "beat", str(scratch / "beat"),
                        str(scratch / "out"), "--no-audio", "-q", "--hands", "--body-model",
                        str(scratch / "SMPLX_NEUTRAL_2020.npz")], check=True)
        motion = load_motion(scratch / "out" / "new_joint_vecs_hands" / f"{CLIP}.npy", title="BEAT2 layout, --hands")
        scene = draw_frame([motion], frame=40, view="front", panel_pixels=960)
        # The upper body, where the fingers are.
        save_small(np.asarray(scene.rgba(40))[40:520, 140:820], args.out / "beat2_hands_frame.png")


if __name__ == "__main__":
    main()
