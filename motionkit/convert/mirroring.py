"""``--mirror`` for any dataset: add a mirrored copy ``M{id}`` of every clip to a scan.

HumanML3D's augmentation (``swap_left_right``: x negated, left/right joints
exchanged, data_formats.md §4.1), as MCM applies it to AIST++ and BEAT2
(``aist/mirror.py``, ``beat/mirror.py``: ``M{name}``, same music): each mirrored
clip reads the same source file, keeps the split, the index metadata (AIST++
music id, BPM) and the audio track of its original, and has its joints, extra
joint arrays (``joints60/``) and caption words left/right mirrored.  Training
slices (:mod:`.slicing`) of a mirrored clip are cut from its mirrored joints
over the same frames: ``M{id}_slice{k}`` mirrors ``{id}_slice{k}``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..features.mirror import mirror_caption_lines, mirror_joints, mirror_name
from .dataset import Clip, DatasetScan, Motion

__all__ = ["with_mirrors", "MirroringLoader"]


def _mirror_array(array):
    array = np.asarray(array)
    if array.ndim == 3 and array.shape[1] >= 22 and array.shape[2] == 3:
        # Finger k to finger k for hands (--hands' 52 joints); 22 / 24 joints as before.
        return mirror_joints(array, hands="fixed" if array.shape[1] > 24 else "humanml3d")
    if array.ndim == 2 and array.shape[1] == 623:
        from ..features.mirror import mirror_features
        from ..skeleton_spec import BODY_HANDS52

        return mirror_features(array, BODY_HANDS52)  # --hands features, in closed form
    return array  # not joints (e.g. audio rows): unchanged


@dataclass(eq=False)
class MirroringLoader:
    """Wraps a dataset's loader; clips with ``extra["mirrored"]`` come back mirrored (picklable)."""

    inner: object

    def __call__(self, clip: Clip, raw: bytes) -> Motion:
        motion = self.inner(clip, raw)
        if not clip.extra.get("mirrored"):
            return motion
        span_captions = None
        if motion.span_captions is not None:
            def span_captions(start_s, end_s, inner=motion.span_captions):
                return mirror_caption_lines(inner(start_s, end_s))
        slice_arrays = None
        if motion.slice_arrays is not None:
            def slice_arrays(start, end, inner=motion.slice_arrays):
                return {name: _mirror_array(a) for name, a in inner(start, end).items()}
        return Motion(joints=mirror_joints(motion.joints), fps=motion.fps,
                      captions=mirror_caption_lines(motion.captions),
                      extra_arrays={name: _mirror_array(a) for name, a in motion.extra_arrays.items()},
                      span_captions=span_captions, slice_arrays=slice_arrays)


def with_mirrors(scan: DatasetScan) -> DatasetScan:
    """The scan plus a mirrored copy ``M{id}`` of every clip (options record ``mirror: True``)."""
    mirrored = [dataclasses.replace(clip, seq_id=mirror_name(clip.seq_id), info=dict(clip.info),
                                    extra={**clip.extra, "mirrored": True})
                for clip in scan.clips]
    return dataclasses.replace(scan, clips=[*scan.clips, *mirrored], loader=MirroringLoader(scan.loader),
                               options={**scan.options, "mirror": True})
