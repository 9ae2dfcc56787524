"""Per-clip scoring of the co-speech protocol and the pooled summaries (see :mod:`motionkit.evaluation.speech`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..audio.onsets import load_speech
from ..body.kinematics import forward_kinematics
from ..exceptions import ParameterError
from ..metrics.beat_consistency import motion_speed
from ..metrics.face import FaceTotals
from ..metrics.fgd import fgd
from ..metrics.l1div import l1_diversity
from ..metrics.srgr import srgr_rate
from .speech_inputs import SpeechMotion, semantic_weights
from .speech_protocol import SPEECH_FPS, SpeechOptions, clip_bc

__all__ = ["ClipScorer"]

_POSITION_METRICS = ("bc", "l1div", "srgr")


def _nan_if_empty(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


class ClipScorer:
    """Scores clips one at a time and keeps the running sums of the pooled metrics.

    Parameters
    ----------
    metrics : list of str
        Names of :data:`motionkit.evaluation.speech.SPEECH_METRICS` to compute.
    options : SpeechOptions
    body_model : path, optional
        SMPL-X model file (positions of SMPL-X motions, face vertices).
    fgd_weights : path or mapping, optional
    mean_velocity : np.ndarray (55,), optional
        BC's per-joint speed scale.
    semantic_dir : Path, optional
    device : str
    """

    def __init__(self, metrics, options: SpeechOptions, *, body_model=None, fgd_weights=None, mean_velocity=None,
                 semantic_dir=None, device="cpu"):
        self.metrics, self.options, self.semantic_dir = list(metrics), options, semantic_dir
        self.body = self.face = self.encoder = None
        if body_model is not None and any(name in self.metrics for name in _POSITION_METRICS):
            from ..body.model_files import load_body_model

            self.body = load_body_model(body_model)
        if any(name.startswith("face") for name in self.metrics):
            from ..body.face import load_face_model

            self.face = load_face_model(body_model)
            # Vertices neither the jaw nor an expression moves are equal in both motions (same betas).
            self.face_vertices = self.face.moving_vertices
        if "fgd" in self.metrics:
            from ..speech import load_fgd_encoder

            self.encoder = load_fgd_encoder(fgd_weights, device=device)
        self.speed_scale = mean_velocity
        self.scale_source = "mean-velocity file" if mean_velocity is not None else None
        self.rows, self.details, self._rest = [], {}, {}
        self.sums = {"bc": [0.0, 0], "l1div": [0.0, 0], "srgr": [0.0, 0]}
        self.face_totals, self.features, self.set_positions = FaceTotals(), {"pred": [], "gt": []}, []

    # ------------------------------------------------------------------ positions
    def _rest_joints(self, betas) -> np.ndarray:
        betas = np.zeros(0) if betas is None else np.asarray(betas, dtype=np.float64)
        key = betas.tobytes()
        if key not in self._rest:
            self._rest = {key: self.body.rest_joints(betas)}  # clips of one speaker share betas
        return self._rest[key]

    def positions(self, motion: SpeechMotion, betas) -> np.ndarray:
        """Joint positions (T, J, 3) of a motion: SMPL-X FK in the body frame (or with the root), or its joints."""
        if motion.kind == "joints":
            return motion.joints if self.options.with_root else motion.joints - motion.joints[:, :1]
        if self.body is None or self.body.num_joints != 55:
            raise ParameterError("positions of SMPL-X motions need an SMPL-X body model (55 joints): --body-model")
        rotations = motion.poses.reshape(len(motion.poses), 55, 3).copy()
        translation = None
        if self.options.with_root:
            translation = motion.trans
        else:
            rotations[:, 0] = 0.0  # the reference poses with global_orient = 0, transl = 0
        return forward_kinematics(rotations, rest_joints=self._rest_joints(betas), parents=self.body.parents,
                                  translation=translation)

    # ------------------------------------------------------------------ one clip
    def score(self, clip: str, prediction: SpeechMotion, gt: SpeechMotion | None, audio_path: Path | None) -> dict:
        """Score one clip (prediction and ground truth cut to the shorter) and add it to the sums."""
        row, warnings = {"id": clip, "input": prediction.kind}, []
        if gt is not None:
            frames = min(prediction.frames, gt.frames)
            if abs(prediction.frames - gt.frames) > SPEECH_FPS:
                warnings.append(f"prediction has {prediction.frames} frames, ground truth {gt.frames}: "
                                f"both cut to {frames}")
            prediction, gt = prediction.cut(frames), gt.cut(frames)
        row["frames"] = prediction.frames
        betas = gt.betas if gt is not None and gt.betas is not None else prediction.betas
        if any(name in self.metrics for name in _POSITION_METRICS):
            positions = self.positions(prediction, betas)
            self._score_positions(clip, row, positions, gt, betas, audio_path, warnings)
        if self.face is not None:
            self._score_face(row, prediction, gt, betas)
        if self.encoder is not None:
            self._encode(prediction, gt)
        row["warnings"] = warnings
        self.rows.append(row)
        return row

    def _score_positions(self, clip, row, positions, gt, betas, audio_path, warnings) -> None:
        row["joints"] = int(positions.shape[1])
        if "bc" in self.metrics:
            self._score_bc(clip, row, positions, audio_path, warnings)
        if "l1div" in self.metrics:
            row["l1div"] = l1_diversity([positions])
            self.sums["l1div"][0] += row["l1div"] * len(positions)
            self.sums["l1div"][1] += len(positions)
            if self.options.l1div_center == "set":
                self.set_positions.append(positions.astype(np.float32))
        if "srgr" in self.metrics:
            gt_positions = self.positions(gt, betas)
            joints = min(positions.shape[1], gt_positions.shape[1])
            weights = semantic_weights(self._semantic_file(clip), len(positions))
            row["srgr"] = srgr_rate(positions[:, :joints], gt_positions[:, :joints], semantic=weights,
                                    threshold=self.options.srgr_threshold, distance=self.options.srgr_distance,
                                    scale=self.options.srgr_scale)
            self.sums["srgr"][0] += row["srgr"] * len(positions)
            self.sums["srgr"][1] += len(positions)

    def _semantic_file(self, clip: str) -> Path:
        path = Path(self.semantic_dir) / f"{clip}.txt"
        if not path.is_file():
            raise ParameterError(f"no semantic labels for {clip!r}: {path} not found (SRGR)")
        return path


        return self.speed_scale

    def _scale_for(self, clip: str, positions: np.ndarray):
        if self.speed_scale is None and self.options.bc_speed_scale == "first-clip-max":
            # The reference keeps the first clip's largest speed for every later clip.
            self.speed_scale = float(motion_speed(positions, velocity=self.options.bc_velocity).max())
            self.scale_source = (f"no mean-velocity file: the largest joint speed of the first clip ({clip}, "
                                 f"{self.speed_scale:.4g} m/s), kept for every clip, as the reference")
        return self.speed_scale

    def _score_bc(self, clip, row, positions, audio_path, warnings) -> None:
        beats = clip_bc(positions, load_speech(audio_path), self._scale_for(clip, positions), self.options)
        row.update(bc=beats.bc, onsets=int(beats.onsets.size), motion_beats=int(sum(map(len, beats.motion_beats))))
        row["speech"] = Path(audio_path).name
        if math.isnan(beats.bc):
            warnings.append("no speech onsets in the scored audio: BC undefined, left out of the mean")
        else:
            self.sums["bc"][0] += beats.bc * beats.scored
            self.sums["bc"][1] += beats.scored
        self.details[clip] = {"onsets": beats.onsets.tolist(), "motion_beats": [b.tolist() for b in beats.motion_beats],
                              "joints": list(self.options.bc_joints), "start": beats.start, "scored": beats.scored,
                              "bc": beats.bc}

    def _score_face(self, row, prediction, gt, betas) -> None:
        from ..body.face import face_vertex_blocks

        for motion, name in ((prediction, "prediction"), (gt, "ground truth")):
            if motion.expressions is None:
                raise ParameterError(f"{motion.source}: face metrics need the {name}'s 'expressions'")
        clip_totals, chosen = FaceTotals(), self.face_vertices
        blocks = zip(*(face_vertex_blocks(self.face, motion.poses[:, 66:69], motion.expressions, betas=betas,
                                          vertices=chosen) for motion in (prediction, gt)))
        for index, (pred_block, gt_block) in enumerate(blocks):
            clip_totals.add(pred_block, gt_block, continues=index > 0, coordinates=3 * self.face.num_vertices)
        row["face_mse"] = clip_totals.mse()
        row["face_lvd"] = clip_totals.lvd(per_difference=self.options.lvd_per_difference)
        self.face_totals.merge(clip_totals)

    def _encode(self, prediction, gt) -> None:
        from ..speech import rotation_6d

        for name, motion in (("pred", prediction), ("gt", gt)):
            self.features[name].append(self.encoder.features(rotation_6d(motion.poses),
                                                             frame_multiple=self.options.fgd_frame_multiple))

    # ------------------------------------------------------------------ the set
    def summary(self) -> dict:
        """The pooled values, as the reference's ``avg()`` / ``compute()``."""
        summary = {}
        if "fgd" in self.metrics:
            summary["fgd"] = fgd(np.concatenate(self.features["pred"]), np.concatenate(self.features["gt"]),
                                 eps=self.options.fgd_eps)
        for name in ("bc", "l1div", "srgr"):
            if name in self.metrics:
                summary[name] = _nan_if_empty(*self.sums[name])
        if "l1div" in self.metrics and self.options.l1div_center == "set":
            summary["l1div"] = l1_diversity(self.set_positions, center="set")
        if self.face is not None:
            summary["face_mse"] = self.face_totals.mse()
            summary["face_lvd"] = self.face_totals.lvd(per_difference=self.options.lvd_per_difference)
        return {name: summary[name] for name in self.metrics}

    def info(self) -> dict:
        options, info = self.options, {}
        if "bc" in self.metrics:
            info["bc"] = (f"onsets librosa onset_detect 16 kHz hop 512; motion beats argrelextrema order "
                          f"{options.bc_order} of joint speed / scale > {options.bc_threshold:g}; sigma "
                          f"{options.bc_sigma:g} s; joints {list(options.bc_joints)}; {options.bc_trim_seconds} s "
                          f"left out at both ends; {options.bc_direction}; clips weighted by scored frames")
            info["bc_speed_scale"] = self.scale_source or "no mean-velocity file: each clip's own largest joint speed"
        joints = sorted({row["joints"] for row in self.rows if "joints" in row})
        if "l1div" in self.metrics and joints != [55]:
            info["l1div_note"] = (f"L1div sums over J x 3 coordinates with J = {joints}: not comparable with the "
                                  "55-joint BEAT2 numbers")
        if "fgd" in self.metrics:
            rows = [sum(len(f) for f in self.features[name]) for name in ("pred", "gt")]
            info["fgd"] = (f"VAESKConv features of 55 x 6D rotations, clips cut to a multiple of "
                           f"{options.fgd_frame_multiple} frames, {rows[0]} / {rows[1]} feature rows (pred / gt), "
                           f"ridge {options.fgd_eps:g}")
        if self.body is not None:
            info["body_model"] = f"{self.body.path} (sha256 {self.body.sha256[:12]}...)"
        info["positions"] = ("SMPL-X FK with the ground truth's betas, " if self.body is not None else "") + (
            "with global orientation and translation" if options.with_root
            else "body frame (global orientation and translation dropped; joint inputs: pelvis subtracted)")
        return info
