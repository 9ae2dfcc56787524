"""The BEAT2 co-speech evaluation (EMAGE's metrics) as one call.

:func:`evaluate_speech` scores a folder of generated co-speech motions with
the BEAT2 protocol of PantoMatrix (``train_emage_audio.py::evaluation_fn``,
``emage_evaltools/mertic.py``; :mod:`motionkit.evaluation.speech_protocol`):
FGD, BC, L1div, SRGR, face MSE and LVD, at 30 FPS.  Inputs are described in
:mod:`motionkit.evaluation.speech_inputs`; the result is the plain
``{"summary", "per_sequence", "info"}`` dict of :func:`motionkit.report.render`.

Each metric needs some of the inputs; ``metrics="all"`` computes those whose
inputs were given and lists the others under ``info["skipped"]``, a metric
named explicitly without its inputs is an error:

====================  =========================================================
``fgd``               BEAT2 ``gt_dir``, ``fgd_weights``, SMPL-X (``.npz``) predictions, torch
``bc``                speech (``audio_dir`` or ``gt_dir/wave16k``) and positions
``l1div``             positions
``srgr``              positions, ground-truth positions, semantic labels (``sem/``)
``face_mse``, ``face_lvd``  BEAT2 ``gt_dir``, ``body_model``, ``.npz`` predictions with ``expressions``
====================  =========================================================

Positions are SMPL-X forward kinematics of ``.npz`` predictions (needs
``body_model``, ``SMPLX_NEUTRAL_2020.npz``) or the joints of ``.npy`` predictions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps
from .speech_inputs import find_audio, gt_layout, prediction_files, read_gt, read_mean_velocity, read_prediction, \
    split_clips
from .speech_protocol import SPEECH_FIXES, SPEECH_FPS, SpeechOptions, with_fixes
from .speech_scoring import ClipScorer

__all__ = ["SPEECH_METRICS", "evaluate_speech"]

#: The co-speech metrics, in report order.
SPEECH_METRICS = ("fgd", "bc", "l1div", "srgr", "face_mse", "face_lvd")


@dataclass
class _Sources:
    """What was given, decided before any motion is read."""

    files: dict
    gt_dir: Path | None
    gt_kind: str | None
    audio_dir: Path | None
    body_model: object
    fgd_weights: object
    semantic_dir: Path | None
    notes: dict = field(default_factory=dict)

    @property
    def smplx_predictions(self) -> bool:
        return all(path.suffix == ".npz" for path in self.files.values())

    def missing(self, metric: str) -> str | None:
        """Why ``metric`` cannot be computed from these inputs (``None``: it can)."""
        positions = self.body_model is not None or not any(p.suffix == ".npz" for p in self.files.values())
        beat2 = self.gt_kind == "beat2"
        checks = {
            "fgd": [(beat2, "a BEAT2 ground-truth folder (--gt with smplxflame_30/)"),
                    (self.fgd_weights is not None, "the encoder weights (--fgd-weights AESKConv_240_100.bin)"),
                    (self.smplx_predictions, "SMPL-X (.npz) predictions")],
            "bc": [(positions, "--body-model for .npz predictions"),
                   (self.audio_dir is not None or beat2, "speech (--audio DIR or --gt BEAT2 folder)")],
            "l1div": [(positions, "--body-model for .npz predictions")],
            "srgr": [(positions, "--body-model for .npz predictions"), (self.gt_dir is not None, "--gt"),
                     (self.gt_kind != "beat2" or self.body_model is not None, "--body-model for the ground truth"),
                     (self.semantic_dir is not None and self.semantic_dir.is_dir(),
                      "semantic labels (--semantic DIR or GT/sem/)")],
            "face": [(beat2, "a BEAT2 ground-truth folder (--gt with smplxflame_30/)"),
                     (self.body_model is not None, "--body-model (SMPL-X with expressions)"),
                     (self.smplx_predictions, "SMPL-X (.npz) predictions")],
        }
        reasons = [reason for ok, reason in checks["face" if metric.startswith("face") else metric] if not ok]
        return "needs " + " and ".join(reasons) if reasons else None


def _selected(metrics, sources: _Sources) -> tuple[list, dict]:
    automatic = metrics is None or metrics == "all" or list(np.atleast_1d(metrics)) == ["all"]
    names = list(SPEECH_METRICS) if automatic else ([metrics] if isinstance(metrics, str) else list(metrics))
    chosen, skipped = [], {}
    for name in names:
        if name not in SPEECH_METRICS:
            raise ParameterError(f"unknown co-speech metric {name!r}; expected one of {list(SPEECH_METRICS)} or 'all'")
        why = sources.missing(name)
        if why is None:
            chosen.append(name)
        elif automatic:
            skipped[name] = why
        else:
            raise ParameterError(f"{name} {why}")
    if not chosen:
        raise ParameterError("no co-speech metric can be computed from these inputs: "
                             + "; ".join(f"{name} {why}" for name, why in skipped.items()))
    return [name for name in SPEECH_METRICS if name in chosen], skipped


def _clips(sources: _Sources, split: str) -> tuple[list, list]:
    """The clips scored (the split's, in list order; without ``gt_dir``: every prediction) and the extra files."""
    if sources.gt_dir is None:
        return list(sources.files), []
    clips = split_clips(sources.gt_dir, split)
    missing = [clip for clip in clips if clip not in sources.files]
    if missing:
        raise ParameterError(f"{len(missing)} clips of split {split!r} have no prediction in the prediction "
                             f"folder (first: {missing[0]})")
    return clips, sorted(set(sources.files) - set(clips))


def _sources(pred_dir, gt_dir, audio_dir, body_model, fgd_weights, semantic_dir) -> _Sources:
    gt_root = None if gt_dir is None else Path(gt_dir)
    kind = None if gt_root is None else gt_layout(gt_root)
    for name, folder in (("audio", audio_dir), ("semantic label", semantic_dir)):  # given explicitly: must exist
        if folder is not None and not Path(folder).is_dir():
            raise ParameterError(f"{name} folder not found: {folder}")
    if semantic_dir is None and kind == "beat2":
        semantic_dir = gt_root / "sem"  # BEAT2's own labels, when the folder has them
    return _Sources(prediction_files(pred_dir), gt_root, kind, None if audio_dir is None else Path(audio_dir),
                    body_model, fgd_weights, None if semantic_dir is None else Path(semantic_dir))


def evaluate_speech(pred_dir, *, gt_dir=None, audio_dir=None, metrics="all", fgd_weights=None,
                    mean_velocity=None, body_model=None, semantic_dir=None, split: str = "test",
                    fps: float = 20.0, options: SpeechOptions | None = None, fixes=(), device="cpu",
                    details: bool = False, progress=None) -> dict:
    """Score generated co-speech motion with the BEAT2 / EMAGE protocol.

    Parameters
    ----------
    pred_dir : path
        One ``{clip}.npz`` (SMPL-X) or ``{clip}.npy`` (joints / 263) per clip.
    gt_dir : path, optional
        BEAT2 language folder or ``motionkit convert beat`` folder; its ``split``
        lists the clips scored (every one needs a prediction).  Without it every
        prediction is scored, with its own betas, by BC and L1div only.
    audio_dir : path, optional
        ``{clip}.wav`` speech (default: ``gt_dir/wave16k``).
    metrics : "all" or names of :data:`SPEECH_METRICS`
    fgd_weights : path or mapping, optional
        ``AESKConv_240_100.bin`` (:func:`motionkit.speech.load_fgd_encoder`).
    mean_velocity : path or array (55,), optional
        ``mean_vel_smplxflame_30.npy``: BC's per-joint speed scale.
    body_model : path, optional
        ``SMPLX_NEUTRAL_2020.npz``: positions of ``.npz`` motions, face vertices.
    semantic_dir : path, optional
        BEAT ``sem`` labels ``{clip}.txt`` for SRGR (default: ``gt_dir/sem``).
    split : str
        ``"test"`` (protocol), ``"val"``, ``"all"``, or several joined by ``+``.
    fps : float
        Frame rate of ``.npy`` predictions (resampled to 30 FPS).
    options : SpeechOptions, optional
        Protocol settings (default: the reference's); ``fixes`` applies named
        :data:`motionkit.evaluation.speech_protocol.SPEECH_FIXES` on top.
    device : str
        torch device of the FGD encoder.
    details : bool
        Also return ``result["details"]``: per clip the onsets and motion beats of BC.
    progress : callable, optional
        Called with 1 after each clip.
    """
    fps = valid_fps(fps)
    options = with_fixes(options, fixes)
    sources = _sources(pred_dir, gt_dir, audio_dir, body_model, fgd_weights, semantic_dir)
    chosen, skipped = _selected(metrics, sources)
    clips, extra = _clips(sources, split)
    scale = None if mean_velocity is None else (
        read_mean_velocity(mean_velocity) if isinstance(mean_velocity, (str, Path)) else np.asarray(mean_velocity))
    scorer = ClipScorer(chosen, options, body_model=body_model, fgd_weights=fgd_weights, mean_velocity=scale,
                        semantic_dir=sources.semantic_dir, device=device)
    rows = []
    for clip in clips:
        prediction = read_prediction(sources.files[clip], fps=fps)
        gt = None if sources.gt_dir is None else read_gt(sources.gt_dir, clip)
        audio = find_audio(clip, audio_dir=sources.audio_dir, gt_dir=sources.gt_dir) if "bc" in chosen else None
        rows.append(scorer.score(clip, prediction, gt, audio))
        if progress is not None:
            progress(1)
    result = {"summary": scorer.summary(), "per_sequence": rows,
              "info": _info(scorer, sources, clips, extra, skipped, split, fps, fixes)}
    if details:
        result["details"] = scorer.details
    return result


def _info(scorer, sources, clips, extra, skipped, split, fps, fixes) -> dict:
    info = {"protocol": "BEAT2 / EMAGE (PantoMatrix emage_evaltools/mertic.py, evaluation_fn)",
            "metric_fps": SPEECH_FPS, "clips": len(clips),
            "split": f"{split} of {sources.gt_dir}" if sources.gt_dir is not None else "every prediction (no --gt)"}
    kinds = sorted({path.suffix for path in sources.files.values()})
    info["predictions"] = ", ".join(kinds)
    if ".npy" in kinds and fps != SPEECH_FPS:
        info["resampling"] = f".npy predictions {fps:g} -> {SPEECH_FPS:g} FPS, time-aligned linear interpolation"
    info.update(scorer.info())
    if fixes:
        info["fixes"] = "; ".join(f"{name}: removes '{SPEECH_FIXES[name][1]}'" for name in fixes)
    if extra:
        info["ignored_predictions"] = f"{len(extra)} files not in the split (first: {extra[0]})"
    if skipped:
        info["skipped"] = "; ".join(f"{name} {why}" for name, why in skipped.items())
    warnings = [f"{row['id']}: {message}" for row in scorer.rows for message in row.get("warnings", [])]
    if warnings:
        info["warnings"] = "; ".join(warnings)
    return info
