"""BEAT2 / BEATX (``smplxflame_30/*.npz`` SMPL-X fits, 30 FPS, y-up) -> HumanML3D-layout folder.

Per sequence (data_formats.md §2.2, §4.6):

1. ``poses`` (T, 165) axis-angle (``[0:3]`` global orientation, ``[3:66]`` the
   21 body joints), ``trans`` (T, 3) metres, ``betas`` (300,),
   ``mocap_frame_rate`` (30) from the ``.npz`` (read with ``allow_pickle=False``);
2. the first 22 SMPL-X joints by FK.  With ``--body-model SMPLX_NEUTRAL_2020.npz``
   the rest joints are ``J_regressor @ (v_template + shapedirs . betas)`` for
   each sequence's betas (expressions, which only move the face, are taken as
   zero).  Without a model file the embedded SMPL MALE zero-shape skeleton is
   used: HumanML3D retargets every bone length, so only the small rest bone
   *direction* differences between the two bodies remain (recorded in the
   manifest);
3. no axis change (y-up); 30 -> 20 FPS by time-aligned linear interpolation of
   the positions (a 3:2 ratio: HumanML3D's ``int(30 / 20) = 1`` stride would
   keep 30 FPS mislabelled as 20);
4. ``joints_to_hml263``.

Texts are the spoken transcript of ``textgrid/{id}.TextGrid``; audio features
come from ``wave16k/{id}.wav``; splits from ``train_test_split.csv`` (``id,type``).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, load_body_model, smplx_body_joints
from ..exceptions import MotionkitError
from ..io import load_npz
from .runner import Conversion, InputError, Sequence, Track, sha256_file
from .textgrid import read_textgrid, transcript
from .texts import speech_captions

__all__ = ["load_beat_motion", "beat_conversion", "BEAT2_FPS"]

BEAT2_FPS = 30.0
_REST_CACHE: dict = {}


def _rest_joints_for(betas: np.ndarray, context: dict) -> np.ndarray:
    model = context.get("body_model")
    if model is None:
        return context["rest_joints"]
    key = betas.tobytes()
    if key not in _REST_CACHE:
        if len(_REST_CACHE) > 64:
            _REST_CACHE.clear()
        _REST_CACHE[key] = model.rest_joints(betas)
    return _REST_CACHE[key]


def load_beat_motion(sequence: Sequence, raw: bytes, context: dict):
    """Joints of one BEAT2 ``.npz`` (the converter's ``load_motion``)."""
    try:
        archive = load_npz(raw, name=sequence.input_name)  # member headers checked before data (motionkit.io)
    except Exception as error:
        raise InputError(f"unreadable npz: {type(error).__name__}: {error}") from None
    with archive:
        missing = [key for key in ("poses", "trans") if key not in archive.files]
        if missing:
            raise InputError(f"missing keys: {', '.join(missing)} (has {', '.join(sorted(archive.files))})")
        try:
            poses = np.asarray(archive["poses"], dtype=np.float64)
            trans = np.asarray(archive["trans"], dtype=np.float64)
            betas = (np.asarray(archive["betas"], dtype=np.float64).reshape(-1) if "betas" in archive.files
                     else np.zeros(0))
            fps = float(np.asarray(archive["mocap_frame_rate"]).reshape(-1)[0]) if "mocap_frame_rate" in archive.files \
                else float(context["default_fps"])
        except (TypeError, ValueError) as error:
            raise InputError(f"non-numeric arrays: {error}") from None
    if poses.ndim == 3 and poses.shape[2] == 3:
        poses = poses.reshape(len(poses), -1)
    if poses.ndim != 2 or poses.shape[1] < 66 or poses.shape[1] % 3:
        raise InputError(f"poses must have shape (T, 165) (at least 66 columns), got {poses.shape}")
    if trans.shape != (len(poses), 3):
        raise InputError(f"trans must have shape ({len(poses)}, 3) to match poses, got {trans.shape}")
    if len(poses) == 0:
        raise InputError("zero frames")
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(f"mocap_frame_rate must be positive, got {fps}")
    for name, array in (("poses", poses[:, :66]), ("trans", trans), ("betas", betas)):
        if not np.all(np.isfinite(array)):
            raise InputError(f"{name} contains NaN or inf")
    rest = _rest_joints_for(betas, context)
    joints = smplx_body_joints(poses[:, :66], rest_joints=rest, parents=context["parents"], translation=trans)

    textgrid = sequence.extra.get("textgrid")
    if not textgrid or not Path(textgrid).is_file():
        raise InputError(f"missing transcript {textgrid or '(no .TextGrid)'}")
    try:
        words = transcript(read_textgrid(textgrid))
    except MotionkitError as error:
        raise InputError(f"unreadable transcript: {error}") from None
    return joints, fps, {}, speech_captions(words)


def _read_split_csv(path: Path) -> dict:
    splits = {}
    if not path.is_file():
        return splits
    with open(path, newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            name = (row.get("id") or "").strip()
            kind = (row.get("type") or "").strip()
            if name:
                splits[name] = kind
    return splits


def _first_existing(*paths: Path) -> Path | None:
    return next((p for p in paths if p.is_file()), None)


def beat_conversion(root, out, *, audio: bool = True, body_model=None, resample: str = "auto") -> Conversion:
    """Scan a BEAT2 folder and describe its conversion.

    Parameters
    ----------
    root : path
        A language folder (``beat_english_v2.0.0/`` with ``smplxflame_30/``,
        ``wave16k/``, ``textgrid/``, ``train_test_split.csv``), a folder of
        several, or a flat folder of ``{id}.npz`` / ``.wav`` / ``.TextGrid``.
    out : path
        Output folder.
    audio : bool
        Compute ``audio_features/`` from each sequence's wav.
    body_model : path, optional
        SMPL-X model file (``SMPLX_NEUTRAL_2020.npz``) for shape-aware rest joints.
    resample : {"auto", "linear"}
        30 -> 20 FPS method (``auto`` = linear; a stride cannot do 3:2).

    Returns
    -------
    Conversion
    """
    if resample == "stride":
        raise MotionkitError("BEAT2 is 30 FPS: 30 -> 20 FPS cannot be a stride; use --resample linear")
    root = Path(root).resolve()
    if (root / "smplxflame_30").is_dir():
        files = sorted((root / "smplxflame_30").glob("*.npz"))
    else:
        files = sorted(root.glob("**/smplxflame_30/*.npz")) or sorted(root.glob("*.npz"))
    if not files:
        raise MotionkitError(f"no BEAT2 motions found: expected {root}/smplxflame_30/*.npz")
    inputs, warnings = {}, []
    split_tables = {}
    if body_model is not None:
        model = load_body_model(body_model)
        if model.num_joints < 22:
            raise MotionkitError(f"{body_model} has {model.num_joints} joints; SMPL-X has 55")
        if model.model_type != "smplx":
            warnings.append(f"{body_model} is a {model.model_type} model; BEAT2 was fitted with SMPL-X 2020")
        body = {"model": "file", "path": Path(body_model).name, "sha256": model.sha256,
                "betas": "per sequence (npz betas); expressions taken as zero"}
        inputs[f"body_model/{Path(body_model).name}"] = model.sha256
        rest_joints, parents = model.template_joints, model.parents[:22]
    else:
        model = None
        rest_joints, parents = SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24[:22]
        body = {"model": "embedded SMPL MALE, betas = 0 (approximation: pass --body-model SMPLX_NEUTRAL_2020.npz "
                         "for the SMPL-X rest skeleton of each sequence's betas)"}
        warnings.append("no --body-model: BEAT2 joints use the embedded SMPL MALE rest skeleton "
                        "(bone lengths are retargeted anyway; rest bone directions differ slightly from SMPL-X)")
    sequences, tracks = [], {}
    for path in files:
        seq_id = path.stem
        base = path.parent.parent if path.parent.name == "smplxflame_30" else path.parent
        if base not in split_tables:
            split_path = base / "train_test_split.csv"
            split_tables[base] = _read_split_csv(split_path)
            if split_path.is_file():
                inputs[split_path.relative_to(root).as_posix() if split_path.is_relative_to(root)
                       else split_path.name] = sha256_file(split_path)
        split = split_tables[base].get(seq_id, "")
        parts = seq_id.split("_")
        speaker = "_".join(parts[:2]) if len(parts) >= 2 else ""
        textgrid = _first_existing(base / "textgrid" / f"{seq_id}.TextGrid", path.with_suffix(".TextGrid"))
        if textgrid is not None and textgrid.is_relative_to(root):
            inputs[textgrid.relative_to(root).as_posix()] = sha256_file(textgrid)
        extra = {"textgrid": str(textgrid) if textgrid else str(base / "textgrid" / f"{seq_id}.TextGrid")}
        track = None
        if audio:
            wav = _first_existing(base / "wave16k" / f"{seq_id}.wav", path.with_suffix(".wav")) \
                or base / "wave16k" / f"{seq_id}.wav"
            track = seq_id
            tracks[track] = Track(key=track, path=str(wav),
                                  input_name=wav.relative_to(root).as_posix() if wav.is_relative_to(root) else wav.name)
        sequences.append(
            Sequence(
                seq_id=seq_id,
                input_path=str(path),
                input_name=path.relative_to(root).as_posix(),
                split=split,
                info={"speaker": speaker},
                track=track,
                extra=extra,
            )
        )
    if not any(table for table in split_tables.values()):
        warnings.append("no train_test_split.csv: train/val/test.txt are empty and Mean/Std come from all sequences")
    options = {
        "source_fps": BEAT2_FPS,
        "resample": resample,
        "resample_30_to_20": "linear" if resample == "auto" else resample,
        "body_model": body,
        "axes": "y-up as stored",
        "joints": "first 22 SMPL-X joints (body), jaw/eyes/hands ignored",
        "texts": "spoken transcript of the TextGrid word tier",
        "audio": "librosa 35-d baseline (EDGE) of the speech wav, one row per feature frame" if audio else None,
        "features": "motionkit.features.joints_to_hml263 (HumanML3D, feet threshold 0.002)",
    }
    if audio:
        from .audio import AUDIO_RECIPE

        options["audio_recipe"] = AUDIO_RECIPE
    return Conversion(
        source="beat2",
        root=root,
        out=Path(out),
        sequences=sequences,
        tracks=tracks,
        options=options,
        load_motion=load_beat_motion,
        context={"body_model": model, "rest_joints": np.asarray(rest_joints, dtype=np.float64),
                 "parents": np.asarray(parents), "default_fps": BEAT2_FPS},
        inputs=inputs,
        input_folders=(root,),
        warnings=warnings,
    )
