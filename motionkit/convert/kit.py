"""KIT-ML joint files (``joints/*.npy``, 21 MMM joints, mm, 12.5 FPS) -> KIT-ML-layout folder (251 features).

Reproduces the KIT branch of EricGuo5513/text-to-motion ``scripts/motion_process.py``
(``__main__``: ``process_file(source_data, 0.05)`` on ``kit_mocap_dataset/joints/``)
with :data:`motionkit.skeleton_spec.KIT21`, and its ``cal_mean_variance`` statistics:

- each ``joints/{name}_gt.npy`` ``(T, 21, 3)`` becomes ``new_joint_vecs/{name}.npy``
  ``(T - 1, 251)`` and ``new_joints/{name}.npy`` ``(T - 1, 21, 3)`` (mm), the
  reference's names (``''.join(file[:-7].split('_'))``: ``03950_gt.npy`` -> ``03950``);
- the target skeleton is frame 0 of ``joints/03950_gt.npy`` (``kit_tgt_skel_id``), or
  ``target=`` another file;
- clips whose features are not finite are skipped and reported, as the reference's
  ``np.isnan(rec_ric_data).any()`` check does; ``Mean.npy`` / ``Std.npy`` come from
  every converted clip (:func:`motionkit.features.mean_std` with KIT's groups).

This is a representation writer of its own (the runner of :mod:`.runner` makes the
263 at 20 FPS): the KIT-ML frames are kept as they are, at 12.5 FPS, in millimetres.
Pitfalls when mixing with HumanML3D (docs/converters.md): units (mm, not m), frame
rate (12.5, not 20 FPS: the loaders' 196-frame cap is 15.7 s, not 9.8 s), 251 != 263.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError, ParameterError
from ..folder_layout import ALL_LIST, FEATURES_DIR, JOINTS_DIR, MANIFEST_FILE, MEAN_FILE, STD_FILE
from ..io import load_npy, save_json, save_npy, save_text
from ..skeleton_spec import KIT21, with_target
from .output_folder import OutputLock, check_real_folders, prepare_output

__all__ = ["KitResult", "convert_kit", "kit_output_name", "KIT_TARGET_FILE"]

#: text-to-motion's ``example_id`` of the KIT target skeleton.
KIT_TARGET_FILE = "03950_gt.npy"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


@dataclass
class KitResult:
    """What :func:`convert_kit` did: names converted, skipped (already there), failed (name -> reason)."""

    out: Path
    converted: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)


def kit_output_name(file_name: str) -> str:
    """The reference's output name of a joint file: ``''.join(name[:-7].split('_')) + '.npy'`` for ``*_gt.npy``."""
    stem = file_name[:-7] if file_name.endswith("_gt.npy") else file_name[:-4]
    return "".join(stem.split("_"))


def _joint_files(root: Path) -> list:
    folder = root / "joints" if (root / "joints").is_dir() else root
    files = sorted(p for p in folder.glob("*.npy") if p.is_file() and not p.is_symlink())
    if not files:
        raise MotionkitError(f"no KIT-ML joint files: expected {root}/joints/*.npy (T, 21, 3) in millimetres")
    return files


def _target_spec(files: list, target):
    path = Path(target) if target is not None else next((p for p in files if p.name == KIT_TARGET_FILE), None)
    if path is None:
        raise MotionkitError(
            f"no KIT target skeleton: {KIT_TARGET_FILE} (text-to-motion's kit_tgt_skel_id) is not among the joint "
            "files; pass --target FILE (a (T, 21, 3) joint file whose frame 0 gives the bone lengths)"
        )
    try:
        return with_target(KIT21, load_npy(path), source=path.name)
    except (ParameterError, OSError) as error:
        raise MotionkitError(f"target skeleton {path}: {error}") from None


def _convert_one(path: Path, spec, out: Path, name: str) -> np.ndarray:
    from ..features import features_to_joints, joints_to_features

    joints = load_npy(path)
    if joints.ndim != 3 or joints.shape[1] < 21 or joints.shape[2] != 3:
        raise ParameterError(f"expected KIT joints (T, 21, 3) in mm, got shape {joints.shape}")
    features = joints_to_features(joints[:, :21], spec)
    recovered = np.asarray(features_to_joints(features, spec), dtype=np.float32)
    save_npy(out / JOINTS_DIR / f"{name}.npy", recovered)
    save_npy(out / FEATURES_DIR / f"{name}.npy", features)
    return features


def convert_kit(root, out, *, target=None, overwrite: bool = False, progress=None) -> KitResult:
    """Convert a folder of KIT-ML joint files into ``out`` (see the module docstring).

    Parameters
    ----------
    root : path
        ``kit_mocap_dataset/`` (with ``joints/``) or the ``joints/`` folder itself.
    out : path
        New or empty folder, or a previous ``convert kit`` output (finished clips are
        kept unless ``overwrite``).
    target : path, optional
        Joint file of the target skeleton (default ``joints/03950_gt.npy``).
    progress : callable, optional
        Called with each file name.

    Returns
    -------
    KitResult
    """
    root, out = Path(root), Path(out)
    files = _joint_files(root)
    spec = _target_spec(files, target)
    prepare_output(out, "kit", (root,))
    check_real_folders(out, (FEATURES_DIR, JOINTS_DIR))
    result = KitResult(out=out)
    with OutputLock(out):
        for path in files:
            name = kit_output_name(path.name)
            if progress is not None:
                progress(path.name)
            if not _NAME.fullmatch(name):
                result.failed[path.name] = f"output name {name!r} is not a plain file name"
                continue
            if (out / FEATURES_DIR / f"{name}.npy").exists() and not overwrite:
                result.skipped.append(name)
                continue
            try:
                _convert_one(path, spec, out, name)
                result.converted.append(name)
            except (ParameterError, OSError) as error:
                result.failed[path.name] = str(error)
        _statistics(out, spec, result)
    return result


def _statistics(out: Path, spec, result: KitResult) -> None:
    from ..features import mean_std

    names = sorted(set(result.converted) | set(result.skipped))
    # KIT-ML's own train/val/test lists are not derived from the joints: copy them in; all.txt lists every clip.
    save_text(out / ALL_LIST, "".join(f"{name}\n" for name in names))
    if names:
        mean, std = mean_std([load_npy(out / FEATURES_DIR / f"{n}.npy") for n in names], spec=spec)
        save_npy(out / MEAN_FILE, mean)
        save_npy(out / STD_FILE, std)
    save_json(out / MANIFEST_FILE, {
        "source": "kit", "representation": "motionkit.features.joints_to_features, KIT21 (251 channels)",
        "units": "mm", "fps": spec.fps, "feet_threshold": spec.contact_threshold,
        "target_skeleton": spec.target_source, "clips": len(names),
        "failed": dict(sorted(result.failed.items())),
    })
