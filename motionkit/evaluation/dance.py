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

import io
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..aist_names import music_id_of, music_tempo, sequence_name_in
from ..audio.beats import music_beats
from ..exceptions import ParameterError
from ..features.bounds import valid_position_range
from ..folder_layout import full_list
from ..features.resample import resample
from ..features.stillness import is_too_still, still_note
from ..io import InputFileError, load_npy, read_text_file
from ..metrics.fid import normalize_by
from ..util import valid_choice, valid_fps, valid_numeric
from .dance_metrics import DANCE_METRICS, DanceMetric, sequence_metrics, set_metrics
from .dance_protocol import (  # noqa: F401  (re-exported: the former home of these names)
    EDGE_CLIP_SECONDS,
    EDGE_FPS,
    FACT_SEED_FRAMES,
    FEATURE_FRAMES,
    METRIC_FPS,
    PROTOCOLS,
    Protocol,
    clip_bas as _clip_bas,
    clip_pfc as _clip_pfc,
    dance_features,
    zero_start,
)

__all__ = [
    "DANCE_METRICS",
    "PROTOCOLS",
    "evaluate_dance",
    "load_prediction",
    "reference_bank",
    "reference_paths",
    "zero_start",
    "dance_features",
    "clip_warnings",
    "find_music",
    "beats_of_music",
]

INPUT_KINDS = ("auto", "hml263", "joints")
InputKind = Literal["auto", "hml263", "joints"]
_BEAT_SUFFIXES = (".npy", ".txt")


def _clip_id(path: Path) -> str:
    return path.name.split(".", 1)[0]


def _as_joints(array: np.ndarray, kind: str, source: str) -> tuple[np.ndarray, str]:
    shape = array.shape
    valid_choice(kind, INPUT_KINDS, name="input kind")
    valid_numeric(array, name=source)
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


def load_prediction(path, *, fps: float = 20, kind: InputKind = "auto") -> tuple[np.ndarray, dict]:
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
        Name of a split list in ``gt_dir``: ``"test"`` reads the whole-sequence
        list ``full_test.txt`` when present (a converter's ``test.txt`` lists
        training slices), else ``test.txt``; several joined with ``+``, e.g.
        ``"test+val"``.  ``None``: every clip (Bailando's bank of all AIST++
        sequences but the ignore list).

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
            list_path = root / full_list(name)
            if not os.path.lexists(list_path):
                list_path = root / f"{name}.txt"
            if not os.path.lexists(list_path):
                raise ParameterError(f"split list not found: {list_path}")
            wanted += [line.strip() for line in read_text_file(list_path).splitlines() if line.strip()]
        missing = [clip for clip in wanted if clip not in paths]
        if missing:
            raise ParameterError(
                f"{len(missing)} clips of split {split!r} have no joints in {joints_dir} (first: {missing[0]})"
            )
        paths = {clip: paths[clip] for clip in sorted(set(wanted))}
    if not paths:
        raise ParameterError(f"no .npy joint files in {joints_dir}")
    return paths


def reference_bank(paths, *, protocol: Protocol = "bailando", num_joints: int | None = None, progress=None) -> dict:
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


def find_music(music, clip_id: str) -> Path:
    """The music of prediction ``clip_id``: ``music`` itself if it is a file, else in the folder
    ``music`` the first of ``{clip_id}``, the AIST++ sequence name inside it, then its music id
    (:func:`motionkit.aist_names.music_id_of`: EDGE's ``test_{name}``, FACT's ``{name}_{music}``,
    ``mcm sample``'s ``{name}_000``...), each with ``.wav``, ``.npy``, ``.txt``.  A clip's own
    file is preferred over the shared ``{music id}.wav``; a sequence's own file is not used for a
    motion generated for another music (``{name}_mPO1``)."""
    music_dir = Path(music)
    # Anything there that is not a folder is the user's file: a FIFO or a device is refused by
    # name when it is read (motionkit.io), never reported as "no music".
    if os.path.lexists(music_dir) and not music_dir.is_dir():
        return music_dir
    candidates = [clip_id]
    sequence, music_id = sequence_name_in(clip_id), music_id_of(clip_id)
    if sequence is not None and music_id_of(sequence) == music_id:  # not for FACT's {name}_{other music}
        candidates.append(sequence)
    if music_id is not None:
        candidates.append(music_id)
    tried = []
    for stem in candidates:
        for suffix in (".wav",) + _BEAT_SUFFIXES:
            path = music_dir / f"{stem}{suffix}"
            tried.append(path.name)
            if os.path.lexists(path):
                return path
    raise ParameterError(f"no music for {clip_id!r} in {music_dir} (looked for {', '.join(tried)})")


def _read_beats(path: Path) -> np.ndarray:
    try:
        if path.suffix == ".txt":  # a regular UTF-8 file of at most 64 MiB (a FIFO would hang loadtxt)
            beats = np.loadtxt(io.StringIO(read_text_file(path)), ndmin=1)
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


def beats_of_music(path, protocol: str, clip_id: str) -> np.ndarray:
    """Music beats (60-FPS frames, float64) of a ``.wav`` (the protocol's librosa recipe; FACT's tempo
    prior from the AIST++ music id in ``clip_id``) or a beat file (``.npy`` / ``.txt`` frames or one-hot)."""
    path = Path(path)
    if path.suffix != ".wav":
        return _read_beats(path)
    from ..audio.files import load_audio

    audio, sr = load_audio(path, sr=None, mono=True)  # a regular file, bounded bytes and seconds
    if protocol == "fact":
        # A name without an AIST music id (e.g. take_01_dancer_02_main_v2) gets librosa's default prior.
        music_id = music_id_of(clip_id)
        start_bpm = music_tempo(music_id) if music_id is not None else None
        return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="fact", start_bpm=start_bpm).astype(np.float64)
    return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="bailando").astype(np.float64)


#: The per-clip warning of a prediction that moves too little for kinematic beats.
STILL_WARNING = "barely moves: no kinematic beats, so its BAS means nothing"


def clip_warnings(clip_id: str, joints_60fps: np.ndarray) -> list:
    """Warnings about one prediction, reported in ``info["warnings"]`` and on the terminal.

    The place for per-clip checks; each adds one-line messages.  Today: a
    (near-)frozen pose (:func:`motionkit.features.stillness.is_too_still`).
    """
    return [STILL_WARNING] if is_too_still(joints_60fps, fps=METRIC_FPS) else []


@dataclass
class _Plan:
    """What one call of :func:`evaluate_dance` scores, decided before any file is read."""

    set_names: list
    sequence_names: list
    skipped: dict = field(default_factory=dict)

    @property
    def wants_music(self) -> bool:
        return any(DANCE_METRICS[name].needs_music for name in self.sequence_names)


def _selected_metrics(metrics) -> tuple[list[str], bool]:
    if metrics is None or metrics == "all" or (not isinstance(metrics, str) and list(metrics) == ["all"]):
        return list(DANCE_METRICS), True
    names = [metrics] if isinstance(metrics, str) else list(metrics)
    for name in names:
        if name not in DANCE_METRICS:
            raise ParameterError(f"unknown dance metric {name!r}; expected one of {list(DANCE_METRICS)} or 'all'")
    return names, False


def _missing_input(metric: DanceMetric, has_bank: bool, has_music: bool) -> str | None:
    if metric.needs_bank and not has_bank:
        return "no reference folder (--gt)"
    if metric.needs_music and not has_music:
        return "no music folder (--music)"
    return None


def _plan(metrics, has_bank: bool, has_music: bool) -> _Plan:
    """The metrics to compute: ``"all"`` skips those whose inputs are missing; a named one is an error."""
    selected, automatic = _selected_metrics(metrics)
    chosen, skipped = [], {}
    for name in selected:
        why = _missing_input(DANCE_METRICS[name], has_bank, has_music)
        if why is None:
            chosen.append(name)
        elif automatic:
            skipped[name] = why
        else:
            raise ParameterError(f"{name}: {why}; it needs {DANCE_METRICS[name].needs}")
    return _Plan(set_metrics(chosen), sequence_metrics(chosen), skipped)


def _prediction_files(pred_dir) -> list:
    pred_root = Path(pred_dir)
    if not pred_root.is_dir():
        raise ParameterError(f"prediction folder not found: {pred_root}")
    files = sorted(pred_root.glob("*.npy"))
    if not files:
        raise ParameterError(f"no .npy predictions in {pred_root}")
    return files


def _load_predictions(files, fps, input_kind) -> dict:
    """Clip id -> (60-FPS joints, file info); every file is read before any score is computed."""
    predictions = {}
    for path in files:
        clip = _clip_id(path)
        if clip in predictions:
            raise ParameterError(
                f"two predictions are named {clip!r} in {path.parent} (names are cut at the first dot)")
        predictions[clip] = load_prediction(path, fps=fps, kind=input_kind)
    return predictions


def _score_sequences(predictions, plan: _Plan, music_root, protocol, num_joints, progress):
    """Per-sequence rows (and the features of the set metrics), one prediction at a time."""
    rows, kinetic, geometric, beat_cache = [], [], [], {}
    for clip, (joints, info) in predictions.items():
        row = {"id": clip, "frames_60fps": int(joints.shape[0]), "joints": info["joints"]}
        if plan.set_names:
            k, g = dance_features(joints, protocol=protocol, generated=True, num_joints=num_joints)
            kinetic.append(k)
            geometric.append(g)
        beats = None
        if plan.wants_music:
            path = find_music(music_root, clip)
            if path not in beat_cache:
                beat_cache[path] = beats_of_music(path, protocol, clip)
            row["music"], beats = path.name, beat_cache[path]
        for name in plan.sequence_names:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                row[name] = DANCE_METRICS[name].score(joints, beats, protocol)
        row["warnings"] = clip_warnings(clip, joints)
        rows.append(row)
        if progress is not None:
            progress(1)
    return rows, kinetic, geometric, sorted(beat_cache)


def _normalised_features(bank, kinetic, geometric, info):
    """Bank and prediction features z-scored with the bank statistics; constant columns reported."""
    messages, normalised = [], {}
    for kind, bank_feats, pred_feats in (("kinetic", bank["kinetic"], kinetic),
                                         ("geometric", bank["geometric"], geometric)):
        # A constant bank column blows the predictions up by 1e10; report it instead of hiding it.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RuntimeWarning)
            normalised[kind] = normalize_by(bank_feats, np.stack(pred_feats))
        messages += [f"{kind}: {w.message}" for w in caught]
    if messages:
        info["normalisation_warning"] = "; ".join(messages)
    return normalised


def _score_sets(plan, bank, kinetic, geometric, num_joints, protocol, gt_split, info) -> dict:
    if bank["kinetic"].shape[1] != 3 * num_joints:
        raise ParameterError(f"reference bank has {bank['kinetic'].shape[1] // 3}-joint kinetic features, "
                             f"predictions {num_joints} joints")
    features = _normalised_features(bank, kinetic, geometric, info)
    summary = {name: DANCE_METRICS[name].score(features) for name in plan.set_names}
    info["reference_clips"] = len(bank["ids"])
    info["reference_split"] = gt_split or "all"
    info["feature_frames"] = (f"{FACT_SEED_FRAMES}..{FACT_SEED_FRAMES + FEATURE_FRAMES - 1}" if protocol == "fact"
                              else f"first {FEATURE_FRAMES}")
    info["kinetic_dim"] = int(bank["kinetic"].shape[1])
    if num_joints != 24:
        info["kinetic_note"] = (
            f"kinetic features from {num_joints} joints ({3 * num_joints}-d) and geometric y_min over "
            f"{num_joints} joints: not comparable with published 24-joint (72-d) numbers"
        )
    info["normalisation"] = "z-score with reference-bank mean / std (ddof 0) + 1e-10"
    info["zero_start"] = protocol != "fact"
    return summary


def _music_info(music_paths, protocol) -> str:
    recipe = ("fact (raw onset, tempo prior from the music id, tightness 100)" if protocol == "fact"
              else "bailando (HPSS percussive, median onset, default beat_track)")
    kinds = sorted({"wav" if path.suffix == ".wav" else "beat files" for path in music_paths})
    return ", ".join(f"librosa {recipe} at 60 FPS" if kind == "wav" else "beat files (60-FPS frames, as given)"
                     for kind in kinds)


def _score_means(plan, rows, music_paths, protocol, info) -> dict:
    summary, undefined = {}, {}
    for name in plan.sequence_names:
        summary[name] = _nanmean([row[name] for row in rows], name, undefined)
        metric = DANCE_METRICS[name]
        if metric.info is not None:
            info.update(metric.info(protocol))
        if metric.needs_music:
            info["music_beats"] = _music_info(music_paths, protocol)
    if undefined:
        info["undefined"] = "; ".join(
            f"{name} undefined for {count} sequences (no music beats / static root), left out of the mean"
            for name, count in undefined.items()
        )
    return summary


def _base_info(protocol, rows, fps, num_joints, joint_counts) -> dict:
    info = {"protocol": protocol, "predictions": len(rows), "prediction_fps": float(fps),
            "metric_fps": METRIC_FPS, "joints": num_joints}
    if len(joint_counts) > 1:
        info["joints_note"] = f"predictions mix {sorted(joint_counts)} joints; features use the first {num_joints}"
    return info


def _ordered_summary(summary: dict) -> dict:
    # Summary keys in the order the pre-registry code wrote them: set metrics, then bas, then pfc.
    return {name: summary[name] for name in DANCE_METRICS if name in summary}


def evaluate_dance(
    pred_dir,
    *,
    gt_dir=None,
    music_dir=None,
    metrics="all",
    protocol: Protocol = "bailando",
    fps: float = 20,
    input_kind: InputKind = "auto",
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
        Reference folder; needed by the set metrics (FID, Div).
    music_dir : str or Path, optional
        Music (``.wav``) or beat files; needed by BAS.
    metrics : "all" or sequence of names of :data:`DANCE_METRICS`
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
        "joints", "bas", "pfc", "music", "warnings"}], "info": {...}}``; set
        metrics are in the summary only, sequence metrics are means over the
        sequences.  ``info["warnings"]`` lists the per-clip warnings.
    """
    valid_choice(protocol, PROTOCOLS, name="protocol")
    valid_choice(input_kind, INPUT_KINDS, name="input kind")
    fps = valid_fps(fps)
    plan = _plan(metrics, has_bank=gt_dir is not None or bank is not None, has_music=music_dir is not None)
    files = _prediction_files(pred_dir)
    music_root = Path(music_dir) if plan.wants_music else None
    if music_root is not None and not music_root.is_dir():
        raise ParameterError(f"music folder not found: {music_root}")
    if len(files) < 2 and plan.set_names:
        raise ParameterError(f"FID / Div need at least 2 predictions, found {len(files)} in {Path(pred_dir)}")
    predictions = _load_predictions(files, fps, input_kind)
    joint_counts = {info["joints"] for _, info in predictions.values()}
    num_joints = min(joint_counts)
    if plan.wants_music:  # every music file is found before any score is computed
        for clip in predictions:
            find_music(music_root, clip)
    rows, kinetic, geometric, music_paths = _score_sequences(predictions, plan, music_root, protocol, num_joints,
                                                             progress)
    info = _base_info(protocol, rows, fps, num_joints, joint_counts)
    summary = {}
    if plan.set_names:
        if bank is None:
            bank = reference_bank(reference_paths(gt_dir, split=gt_split), protocol=protocol,
                                  num_joints=num_joints, progress=progress)
        summary.update(_score_sets(plan, bank, kinetic, geometric, num_joints, protocol, gt_split, info))
    summary.update(_score_means(plan, rows, music_paths, protocol, info))
    clip_messages = [f"{row['id']}: {message}" for row in rows for message in row["warnings"]]
    if clip_messages:
        info["warnings"] = "; ".join(clip_messages)
    still = [row["id"] for row in rows if STILL_WARNING in row["warnings"]]
    if still and plan.wants_music:
        info["static_predictions"] = still_note(still, len(rows))
    if plan.skipped:
        info["skipped"] = "; ".join(f"{name}: {why}" for name, why in plan.skipped.items())
    return {"summary": _ordered_summary(summary), "per_sequence": rows, "info": info}


def _nanmean(values, name: str, undefined: dict) -> float:
    finite = [v for v in values if not math.isnan(v)]
    if len(finite) < len(values):
        undefined[name] = len(values) - len(finite)
    return float(np.mean(finite)) if finite else float("nan")
