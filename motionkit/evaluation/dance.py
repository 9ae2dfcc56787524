"""The AIST++ music-to-dance evaluation protocols as one call.

:func:`evaluate_dance` scores a folder of generated dances against a reference
bank and music, the way Bailando (``utils/metrics_new.py``,
``utils/beat_align_score.py``), FACT (mint ``tools/calculate_*``) or EDGE
(``eval/eval_pfc.py``) do, and returns a result dict for
:func:`motionkit.report.render`.

Inputs
------
- **Predictions** (``pred_dir``): ``.npy`` files, one per dance, named by
  sequence (``gBR_sBM_cAll_d04_mBR0_ch01.npy``; anything after the first dot of
  the name is ignored).  Each holds HumanML3D 263-dim features ``(T, 263)``
  (turned into 22 joints with :func:`motionkit.features.hml263_to_joints`),
  joints ``(T, 22|24, 3)`` or flat joints ``(T, 66|72)``, metres, y-up, at
  ``fps``; they are resampled to 60 FPS (time-aligned linear interpolation)
  before any feature is computed.
- **Reference** (``gt_dir``): a converted AIST++ folder (``joints60/{id}.npy``
  ``(T, 24, 3)`` at 60 FPS, split lists ``train.txt`` / ``val.txt`` /
  ``test.txt``), or a plain folder of ``(T, J, 3)`` 60-FPS ``.npy`` joints.
- **Music** (``music_dir``): per prediction ``X``, the first that exists of
  ``X.wav``, ``X.npy``, ``X.txt``, then the same with the AIST++ music id of the
  name (5th underscore field, ``mBR0.wav``...).  ``.npy`` / ``.txt`` files are
  precomputed beats: frame indices at 60 FPS (a boolean ``.npy`` is read as a
  one-hot track).

Protocols (``docs/dance_metrics.md``)
-------------------------------------
``"bailando"``: bank = every reference clip at full length; both sets
zero-started (frame-0 root subtracted); predictions cut to their first 1200
frames (20 s) for the features, full length for BAS; kinetic and geometric
features in their reference variants; FID / Div on features z-scored with the
bank statistics; Bailando BAS (music beat -> nearest motion beat).
``"fact"``: as Bailando but without zero-start, predictions scored on frames
120..1319 (after FACT's 2-s seed motion), FACT BAS (motion beat -> nearest
music beat, +-10-frame minima, music tempo prior from the name) on frames 120
onwards.  ``"edge"``: PFC on consecutive 5-s windows at 30 FPS (other metrics
as ``"bailando"``).  PFC is always computed at 30 FPS (stride 2 from 60 FPS)
with y up, which equals EDGE's z-up frame.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..features.bounds import valid_position_range
from ..io import InputFileError, load_npy
from ..features.beats import aist_music_tempo, kinematic_beats, music_beats
from ..features.geometric import geometric_features
from ..features.kinetic import kinetic_features
from ..features.resample import resample
from ..features.stillness import is_too_still, still_note
from ..metrics.bas import beat_align_score
from ..metrics.diversity import diversity
from ..metrics.fid import fid, normalize_by
from ..metrics.pfc import pfc

__all__ = [
    "DANCE_METRICS",
    "PROTOCOLS",
    "evaluate_dance",
    "load_prediction",
    "reference_bank",
    "reference_paths",
    "zero_start",
    "dance_features",
]

PROTOCOLS = ("bailando", "fact", "edge")
DANCE_METRICS = ("fid_k", "fid_g", "div_k", "div_g", "bas", "pfc")
INPUT_KINDS = ("auto", "hml263", "joints")
#: Frame rate of every AIST++ metric.
METRIC_FPS = 60.0
#: Frames of a generated dance that enter FID / Div (20 s at 60 FPS).
FEATURE_FRAMES = 1200
#: FACT's seed motion: the first 2 s of its outputs are not scored.
FACT_SEED_FRAMES = 120
#: EDGE scores 5-s clips at 30 FPS.
EDGE_FPS = 30.0
EDGE_CLIP_SECONDS = 5.0
_BEAT_SUFFIXES = (".npy", ".txt")


def _clip_id(path: Path) -> str:
    return path.name.split(".", 1)[0]


def zero_start(joints: np.ndarray) -> np.ndarray:
    """Subtract the first frame's root position (joint 0) from every joint of every frame.

    Bailando's normalisation before kinetic / geometric features (it changes only
    the position-dependent energy channel of the reference kinetic features).
    """
    joints = np.asarray(joints)
    return joints - joints[:1, :1]


def _as_joints(array: np.ndarray, kind: str, source: str) -> tuple[np.ndarray, str]:
    shape = array.shape
    if kind not in INPUT_KINDS:
        raise ParameterError(f"input kind must be one of {INPUT_KINDS}, got {kind!r}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ParameterError(f"{source}: expected a numeric array, got dtype {array.dtype}")
    is_263 = array.ndim == 2 and shape[1] == 263
    is_joints = array.ndim == 3 and shape[1] in (22, 24) and shape[2] == 3
    is_flat = array.ndim == 2 and shape[1] in (66, 72)
    if kind == "hml263" and not is_263:
        raise ParameterError(f"{source}: expected HumanML3D features (T, 263), got shape {shape}")
    if kind == "joints" and not (is_joints or is_flat):
        raise ParameterError(f"{source}: expected joints (T, 22|24, 3) or (T, 66|72), got shape {shape}")
    if is_263:
        from ..features import hml263_to_joints

        return np.asarray(hml263_to_joints(array.astype(np.float32)), dtype=np.float32), "hml263"
    if is_joints:
        return array, "joints"
    if is_flat:
        return array.reshape(shape[0], shape[1] // 3, 3), "joints"
    raise ParameterError(
        f"{source}: cannot read shape {shape}; expected HumanML3D features (T, 263), "
        "joints (T, 22|24, 3) or flat joints (T, 66|72)"
    )


def _load_npy_file(path: Path) -> np.ndarray:
    """A numeric ``.npy`` (regular file, header checked before data; :func:`motionkit.io.load_npy`)."""
    try:
        return load_npy(path)
    except InputFileError:
        raise
    except (OSError, ValueError) as error:
        raise ParameterError(f"{path}: not a readable .npy array ({error})") from None


def load_prediction(path, *, fps: float = 20, kind: str = "auto") -> tuple[np.ndarray, dict]:
    """Read one generated dance and bring it to 60 FPS joints.

    Parameters
    ----------
    path : str or Path
        ``.npy`` file (no pickles) with ``(T, 263)`` features, ``(T, 22|24, 3)``
        joints or ``(T, 66|72)`` flat joints, metres, y-up.
    fps : float
        Frame rate of the file.
    kind : {"auto", "hml263", "joints"}
        What the file holds (``"auto"``: decided by its shape).

    Returns
    -------
    joints_60fps : np.ndarray, shape (T', J, 3)
        Joint positions at 60 FPS (``T' = 3 (T - 1) + 1`` from 20 FPS).
    info : dict
        ``{"kind", "joints", "frames", "fps"}`` of the file as read.
    """
    path = Path(path)
    array = _load_npy_file(path)
    if np.issubdtype(array.dtype, np.number) and not np.all(np.isfinite(array)):
        raise ParameterError(f"{path}: contains NaN or inf values")
    try:
        joints, detected = _as_joints(array, kind, str(path))
    except ParameterError as error:  # from hml263_to_joints: say which file
        raise ParameterError(error if str(path) in str(error) else f"{path}: {error}") from None
    if joints.shape[0] < 3:
        raise ParameterError(f"{path}: a dance needs at least 3 frames, got {joints.shape[0]}")
    if not np.all(np.isfinite(joints)):
        largest = float(np.max(np.abs(array)))
        raise ParameterError(f"{path}: finite values whose joints overflow (largest |value| {largest:.3g})")
    valid_position_range(joints, str(path))
    info = {"kind": detected, "joints": int(joints.shape[1]), "frames": int(array.shape[0]), "fps": float(fps)}
    if float(fps) != METRIC_FPS:
        joints = resample(joints, fps, METRIC_FPS, method="linear")
    return joints, info


def reference_paths(gt_dir, *, split: str | None = None) -> dict[str, Path]:
    """Reference clips of a converted AIST++ folder (``joints60/``) or a plain folder of ``.npy`` joints.

    Parameters
    ----------
    gt_dir : str or Path
        The folder.
    split : str, optional
        Name of a split list in ``gt_dir`` (``"test"`` reads ``test.txt``;
        several joined with ``+``, e.g. ``"test+val"``).  ``None``: every clip
        (Bailando's bank of all AIST++ sequences but the ignore list).

    Returns
    -------
    dict
        Clip id -> path, sorted by id.
    """
    root = Path(gt_dir)
    if not root.is_dir():
        raise ParameterError(f"reference folder not found: {root}")
    joints_dir = root / "joints60" if (root / "joints60").is_dir() else root
    paths = {_clip_id(p): p for p in sorted(joints_dir.glob("*.npy"))}
    if split is not None:
        wanted = []
        for name in split.split("+"):
            list_path = root / f"{name}.txt"
            if not list_path.is_file():
                raise ParameterError(f"split list not found: {list_path}")
            wanted += [line.strip() for line in list_path.read_text().splitlines() if line.strip()]
        missing = [clip for clip in wanted if clip not in paths]
        if missing:
            raise ParameterError(
                f"{len(missing)} clips of split {split!r} have no joints in {joints_dir} (first: {missing[0]})"
            )
        paths = {clip: paths[clip] for clip in sorted(set(wanted))}
    if not paths:
        raise ParameterError(f"no .npy joint files in {joints_dir}")
    return paths


def _protocol_frames(joints_60fps: np.ndarray, protocol: str) -> np.ndarray:
    """The frames of a generated dance that enter FID / Div under ``protocol``."""
    if protocol == "fact" and joints_60fps.shape[0] > FACT_SEED_FRAMES + 2:
        return joints_60fps[FACT_SEED_FRAMES : FACT_SEED_FRAMES + FEATURE_FRAMES]
    return joints_60fps[:FEATURE_FRAMES]


def dance_features(joints_60fps, *, protocol: str = "bailando", generated: bool = True, num_joints: int | None = None):
    """Kinetic and geometric features of one 60-FPS clip, prepared as ``protocol`` prepares it.

    Parameters
    ----------
    joints_60fps : array_like, shape (T, J, 3)
        Joints at 60 FPS.
    protocol : {"bailando", "fact", "edge"}
        ``"bailando"`` / ``"edge"``: zero-start; ``"fact"``: raw coordinates.
    generated : bool
        A generated dance is cut to the scored frames (first 1200, or 120..1319
        for FACT); a reference clip is used at full length.
    num_joints : int, optional
        Keep only the first ``num_joints`` joints (22 to compare with
        HumanML3D-style predictions).

    Returns
    -------
    kinetic : np.ndarray, shape (3 J,)
    geometric : np.ndarray, shape (32,)
    """
    if protocol not in PROTOCOLS:
        raise ParameterError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    joints = np.asarray(joints_60fps)
    if num_joints is not None:
        joints = joints[:, :num_joints]
    if generated:
        joints = _protocol_frames(joints, protocol)
    if protocol != "fact":
        joints = zero_start(joints)
    return (
        kinetic_features(joints, fps=METRIC_FPS, variant="reference"),
        geometric_features(joints, variant="reference"),
    )


def reference_bank(paths, *, protocol: str = "bailando", num_joints: int | None = None, progress=None) -> dict:
    """Kinetic and geometric features of every reference clip (full length).

    Parameters
    ----------
    paths : dict or str or Path
        Clip id -> ``.npy`` path (from :func:`reference_paths`), or a folder.
    protocol : {"bailando", "fact", "edge"}
    num_joints : int, optional
        Use only the first ``num_joints`` joints (22 for HumanML3D-style predictions).
    progress : callable, optional
        Called with the number of clips done after each clip.

    Returns
    -------
    dict
        ``{"ids": [...], "kinetic": (N, 3J) float32, "geometric": (N, 32) float32}``.
    """
    if not isinstance(paths, dict):
        paths = reference_paths(paths)
    kinetic, geometric = [], []
    for path in paths.values():
        joints = _load_npy_file(path)
        if joints.ndim != 3 or joints.shape[2] != 3 or joints.shape[1] < 22:
            raise ParameterError(f"{path}: expected reference joints (T, J>=22, 3) at 60 FPS, got shape {joints.shape}")
        if joints.shape[0] < 3:
            raise ParameterError(f"{path}: a reference clip needs at least 3 frames, got {joints.shape[0]}")
        k, g = dance_features(joints, protocol=protocol, generated=False, num_joints=num_joints)
        kinetic.append(k)
        geometric.append(g)
        if progress is not None:
            progress(1)
    return {"ids": list(paths), "kinetic": np.stack(kinetic), "geometric": np.stack(geometric)}


def _music_id(clip_id: str) -> str | None:
    fields = clip_id.split("_")
    if len(fields) > 4 and len(fields[4]) == 4 and fields[4].startswith("m"):
        return fields[4]
    return None


def _find_music(music_dir: Path, clip_id: str) -> Path:
    candidates = [clip_id]
    music_id = _music_id(clip_id)
    if music_id is not None:
        candidates.append(music_id)
    tried = []
    for stem in candidates:
        for suffix in (".wav",) + _BEAT_SUFFIXES:
            path = music_dir / f"{stem}{suffix}"
            tried.append(path.name)
            if path.is_file():
                return path
    raise ParameterError(f"no music for prediction {clip_id!r} in {music_dir} (looked for {', '.join(tried)})")


def _read_beats(path: Path) -> np.ndarray:
    try:
        if path.suffix == ".txt":
            beats = np.loadtxt(path, ndmin=1)
        else:
            beats = load_npy(path)
    except InputFileError:
        raise
    except (OSError, ValueError) as error:
        raise ParameterError(f"{path}: not a readable beat file ({error})") from None
    if beats.ndim != 1:
        raise ParameterError(f"{path}: beats must be a 1-d array of 60-FPS frame indices, got shape {beats.shape}")
    if beats.dtype == bool:
        return np.flatnonzero(beats).astype(np.float64)
    if not np.issubdtype(beats.dtype, np.number) or not np.all(np.isfinite(beats)):
        raise ParameterError(f"{path}: beats must be finite frame indices")
    return beats.astype(np.float64)


def _beats_of_music(path: Path, protocol: str, clip_id: str) -> np.ndarray:
    if path.suffix != ".wav":
        return _read_beats(path)
    import librosa

    try:
        audio, sr = librosa.load(path, sr=None, mono=True)
    except Exception as error:  # librosa / soundfile raise many types for a bad file
        # soundfile's message names the file again: say it once.
        detail = str(error).replace(f"'{path}'", "it").replace(str(path), "it")
        raise ParameterError(f"{path}: cannot read audio ({detail})") from None
    if protocol == "fact":
        start_bpm = aist_music_tempo(clip_id) if _music_id(clip_id) else None
        return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="fact", start_bpm=start_bpm).astype(np.float64)
    return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="bailando").astype(np.float64)


def _clip_bas(joints_60fps: np.ndarray, beats: np.ndarray, protocol: str) -> float:
    if protocol == "fact":
        motion = kinematic_beats(joints_60fps, variant="fact")
        # FACT scores frames 120 onwards, music beats cut to the motion length.
        music = beats[(beats >= FACT_SEED_FRAMES) & (beats < joints_60fps.shape[0])]
        motion = motion[motion >= FACT_SEED_FRAMES]
        return beat_align_score(music, motion, sigma=3, variant="fact")
    motion = kinematic_beats(joints_60fps, variant="bailando")
    # Bailando keeps the music beats that fall within the speed curve (T - 1 frames).
    music = beats[beats < joints_60fps.shape[0] - 1]
    return beat_align_score(music, motion, sigma=3, variant="bailando")


def _clip_pfc(joints_60fps: np.ndarray, protocol: str) -> float:
    joints_30fps = joints_60fps[::2]
    if protocol != "edge":
        return pfc(joints_30fps, fps=EDGE_FPS, up_axis="y")
    window = int(EDGE_FPS * EDGE_CLIP_SECONDS)
    if joints_30fps.shape[0] < 2 * window:
        return pfc(joints_30fps[:window], fps=EDGE_FPS, up_axis="y")
    scores = [
        pfc(joints_30fps[start : start + window], fps=EDGE_FPS, up_axis="y")
        for start in range(0, joints_30fps.shape[0] - window + 1, window)
    ]
    return float(np.mean(scores))


def _selected_metrics(metrics) -> tuple[list[str], bool]:
    if metrics is None or metrics == "all" or (not isinstance(metrics, str) and list(metrics) == ["all"]):
        return list(DANCE_METRICS), True
    names = [metrics] if isinstance(metrics, str) else list(metrics)
    for name in names:
        if name not in DANCE_METRICS:
            raise ParameterError(f"unknown dance metric {name!r}; expected one of {list(DANCE_METRICS)} or 'all'")
    return names, False


def evaluate_dance(
    pred_dir,
    *,
    gt_dir=None,
    music_dir=None,
    metrics="all",
    protocol: str = "bailando",
    fps: float = 20,
    input_kind: str = "auto",
    gt_split: str | None = None,
    bank: dict | None = None,
    progress=None,
) -> dict:
    """Score a folder of generated dances with one AIST++ protocol.

    Parameters
    ----------
    pred_dir : str or Path
        Folder of ``.npy`` predictions (see the module docstring).
    gt_dir : str or Path, optional
        Reference folder; needed by FID and Div.
    music_dir : str or Path, optional
        Music (``.wav``) or beat files; needed by BAS.
    metrics : "all" or sequence of {"fid_k", "fid_g", "div_k", "div_g", "bas", "pfc"}
        ``"all"`` computes every metric whose inputs were given and lists the
        others under ``info["skipped"]``; a metric named explicitly without its
        input is an error.
    protocol : {"bailando", "fact", "edge"}
    fps : float
        Frame rate of the predictions (20 for HumanML3D-style models).
    input_kind : {"auto", "hml263", "joints"}
        What the prediction files hold.
    gt_split : str, optional
        Restrict the reference bank to split lists of ``gt_dir`` (``"test"``,
        ``"test+val"``); default: all clips.
    bank : dict, optional
        A precomputed :func:`reference_bank` (skips reading ``gt_dir``).
    progress : callable, optional
        Called with a count after each clip processed (bank and predictions).

    Returns
    -------
    dict
        ``{"summary": {metric: value}, "per_sequence": [{"id", "frames_60fps",
        "joints", "bas", "pfc", "music"}], "info": {...}}``; FID / Div are set
        metrics (summary only), BAS and PFC are means over the sequences.
    """
    if protocol not in PROTOCOLS:
        raise ParameterError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    selected, automatic = _selected_metrics(metrics)
    pred_root = Path(pred_dir)
    if not pred_root.is_dir():
        raise ParameterError(f"prediction folder not found: {pred_root}")
    pred_files = sorted(pred_root.glob("*.npy"))
    if not pred_files:
        raise ParameterError(f"no .npy predictions in {pred_root}")
    set_metrics = [m for m in selected if m in ("fid_k", "fid_g", "div_k", "div_g")]
    skipped = {}
    if set_metrics and gt_dir is None and bank is None:
        if not automatic:
            raise ParameterError(f"{', '.join(set_metrics)}: FID / Div need the reference folder (--gt)")
        skipped.update({m: "no reference folder (--gt)" for m in set_metrics})
        set_metrics = []
    want_bas = "bas" in selected
    if want_bas and music_dir is None:
        if not automatic:
            raise ParameterError("bas needs the music folder (--music)")
        skipped["bas"] = "no music folder (--music)"
        want_bas = False
    music_root = Path(music_dir) if want_bas else None
    if music_root is not None and not music_root.is_dir():
        raise ParameterError(f"music folder not found: {music_root}")
    want_pfc = "pfc" in selected
    if len(pred_files) < 2 and set_metrics:
        raise ParameterError(f"FID / Div need at least 2 predictions, found {len(pred_files)} in {pred_root}")

    # Predictions first, so that malformed files fail before the bank is built.
    predictions = {}
    joint_counts = set()
    for path in pred_files:
        clip = _clip_id(path)
        if clip in predictions:
            raise ParameterError(f"two predictions are named {clip!r} in {pred_root} (names are cut at the first dot)")
        joints, info = load_prediction(path, fps=fps, kind=input_kind)
        predictions[clip] = (joints, info)
        joint_counts.add(info["joints"])
    num_joints = min(joint_counts)
    music_paths = {clip: _find_music(music_root, clip) for clip in predictions} if want_bas else {}

    rows, kinetic, geometric, still = [], [], [], []
    beat_cache: dict[Path, np.ndarray] = {}
    for clip, (joints, info) in predictions.items():
        row = {"id": clip, "frames_60fps": int(joints.shape[0]), "joints": info["joints"]}
        if set_metrics:
            k, g = dance_features(joints, protocol=protocol, generated=True, num_joints=num_joints)
            kinetic.append(k)
            geometric.append(g)
        if want_bas:
            path = music_paths[clip]
            if path not in beat_cache:
                beat_cache[path] = _beats_of_music(path, protocol, clip)
            row["music"] = path.name
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                row["bas"] = _clip_bas(joints, beat_cache[path], protocol)
            if is_too_still(joints, fps=METRIC_FPS):
                still.append(clip)
        if want_pfc:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                row["pfc"] = _clip_pfc(joints, protocol)
        rows.append(row)
        if progress is not None:
            progress(1)

    summary = {}
    info = {
        "protocol": protocol,
        "predictions": len(rows),
        "prediction_fps": float(fps),
        "metric_fps": METRIC_FPS,
        "joints": num_joints,
    }
    if len(joint_counts) > 1:
        info["joints_note"] = f"predictions mix {sorted(joint_counts)} joints; features use the first {num_joints}"
    if set_metrics:
        if bank is None:
            bank = reference_bank(
                reference_paths(gt_dir, split=gt_split), protocol=protocol, num_joints=num_joints, progress=progress
            )
        bank_k, bank_g = bank["kinetic"], bank["geometric"]
        if bank_k.shape[1] != 3 * num_joints:
            raise ParameterError(
                f"reference bank has {bank_k.shape[1] // 3}-joint kinetic features, predictions {num_joints} joints"
            )
        normalisation_warnings = []
        normalised = {}
        for kind, bank_feats, pred_feats in (("kinetic", bank_k, kinetic), ("geometric", bank_g, geometric)):
            # A constant bank column blows the predictions up by 1e10; report it instead of hiding it.
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", RuntimeWarning)
                normalised[kind] = normalize_by(bank_feats, np.stack(pred_feats))
            normalisation_warnings += [f"{kind}: {w.message}" for w in caught]
        if normalisation_warnings:
            info["normalisation_warning"] = "; ".join(normalisation_warnings)
        (gt_k, pred_k), (gt_g, pred_g) = normalised["kinetic"], normalised["geometric"]
        values = {
            "fid_k": lambda: fid(pred_k, gt_k),
            "fid_g": lambda: fid(pred_g, gt_g),
            "div_k": lambda: diversity(pred_k),
            "div_g": lambda: diversity(pred_g),
        }
        for name in set_metrics:
            summary[name] = values[name]()
        info["reference_clips"] = len(bank["ids"])
        info["reference_split"] = gt_split or "all"
        info["feature_frames"] = (
            f"{FACT_SEED_FRAMES}..{FACT_SEED_FRAMES + FEATURE_FRAMES - 1}"
            if protocol == "fact"
            else f"first {FEATURE_FRAMES}"
        )
        info["kinetic_dim"] = int(bank_k.shape[1])
        if num_joints != 24:
            info["kinetic_note"] = (
                f"kinetic features from {num_joints} joints ({3 * num_joints}-d) and geometric y_min over "
                f"{num_joints} joints: not comparable with published 24-joint (72-d) numbers"
            )
        info["normalisation"] = "z-score with reference-bank mean / std (ddof 0) + 1e-10"
        info["zero_start"] = protocol != "fact"
    undefined = {}
    if want_bas:
        summary["bas"] = _nanmean([row["bas"] for row in rows], "bas", undefined)
        info["bas_variant"] = "fact (motion -> music)" if protocol == "fact" else "bailando (music -> motion)"
        info["bas_sigma_frames"] = 3
        if still:
            info["static_predictions"] = still_note(still, len(rows))
        kinds = sorted({"wav" if path.suffix == ".wav" else "beat files" for path in music_paths.values()})
        recipe = (
            "fact (raw onset, tempo prior from the music id, tightness 100)"
            if protocol == "fact"
            else ("bailando (HPSS percussive, median onset, default beat_track)")
        )
        info["music_beats"] = ", ".join(
            f"librosa {recipe} at 60 FPS" if kind == "wav" else "beat files (60-FPS frames, as given)" for kind in kinds
        )
    if want_pfc:
        summary["pfc"] = _nanmean([row["pfc"] for row in rows], "pfc", undefined)
        info["pfc_frame"] = "30 FPS (stride 2 from 60), y-up" + (
            ", 5-s windows" if protocol == "edge" else ", whole clips"
        )
    if undefined:
        info["undefined"] = "; ".join(
            f"{name} undefined for {count} sequences (no music beats / static root), left out of the mean"
            for name, count in undefined.items()
        )
    if skipped:
        info["skipped"] = "; ".join(f"{name}: {why}" for name, why in skipped.items())
    return {"summary": summary, "per_sequence": rows, "info": info}


def _nanmean(values, name: str, undefined: dict) -> float:
    finite = [v for v in values if not math.isnan(v)]
    if len(finite) < len(values):
        undefined[name] = len(values) - len(finite)
    return float(np.mean(finite)) if finite else float("nan")
