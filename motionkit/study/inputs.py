"""The inputs of ``study make``: the motion files of each method, the music and the text of a clip.

A method's folder is a converted folder (its ``new_joint_vecs/``, else
``new_joints/``) or a plain folder of ``.npy`` motions; the clip id of a file is
its name up to the first dot (as ``motionkit eval``).  Music is looked up as
``motionkit eval --music`` does (:func:`motionkit.evaluation.dance.find_music`:
``{id}.wav``, then the AIST++ music id's ``.wav``) and must be audio; a text is
the first caption of ``TEXTS/{id}.txt`` (HumanML3D ``caption#tokens#start#end``
lines), read through the checked reader.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from ..exceptions import ParameterError
from ..io import InputFileError, read_regular_file
from .plan import StudyClip

__all__ = ["motion_files", "clip_text", "clip_music", "collect_clips", "MAX_TEXT_BYTES"]

#: Largest text file read for a prompt.
MAX_TEXT_BYTES = 1 << 20


def motion_files(folder, *, what: str) -> dict:
    """Clip id -> ``.npy`` file of a method's folder (see the module docstring), sorted by id."""
    root = Path(folder)
    if not root.is_dir():
        raise ParameterError(f"{what} folder not found: {root}")
    for sub in ("new_joint_vecs", "new_joints"):
        if (root / sub).is_dir():
            root = root / sub
            break
    files = {p.name.split(".", 1)[0]: p for p in sorted(root.glob("*.npy"))}
    if not files:
        raise ParameterError(f"{what} folder {root} holds no .npy motion")
    return files


def clip_text(texts_dir, clip: str) -> str:
    """First caption of ``texts_dir/{clip}.txt``, or '' when there is no such file."""
    path = Path(texts_dir) / f"{clip}.txt"
    if not path.exists():
        return ""
    try:
        raw = read_regular_file(path, MAX_TEXT_BYTES)
    except InputFileError:
        raise
    except OSError as error:
        raise ParameterError(f"{path}: cannot read ({error.strerror or error})") from None
    for line in raw.decode("utf-8", errors="replace").splitlines():
        caption = line.split("#", 1)[0].strip()
        if caption:
            return caption[:1000]
    return ""


def clip_music(music, clip: str) -> Path:
    """The audio of ``clip`` (a file for every clip, or looked up in a folder); beat files are refused."""
    from ..evaluation.dance import find_music

    path = find_music(music, clip)
    if path.suffix.lower() in (".npy", ".txt"):
        raise ParameterError(f"{path}: a beat file; the study videos need the music itself (.wav)")
    return path


def _chosen_ids(common: list, ids, pairs: Optional[int], rng) -> list:
    if ids:
        missing = [i for i in ids if i not in common]
        if missing:
            raise ParameterError(f"clip {missing[0]!r} is not in both method folders")
        common = sorted(set(ids))
    if pairs is not None and pairs < len(common):
        common = sorted(common[i] for i in rng.choice(len(common), pairs, replace=False))
    return common


def collect_clips(a_dir, b_dir, *, gt_dir=None, music=None, texts_dir=None, ids=(), pairs=None, seed: int = 0,
                  need_text: bool = False) -> list:
    """The :class:`StudyClip` of every id in both method folders (or of ``ids``; ``pairs`` of them
    drawn with ``seed`` when there are more), with music and text when given."""
    import numpy as np

    a_files, b_files = motion_files(a_dir, what="--a"), motion_files(b_dir, what="--b")
    gt_files = motion_files(gt_dir, what="--gt") if gt_dir is not None else {}
    common = sorted(set(a_files) & set(b_files))
    if not common:
        raise ParameterError(f"no clip id is in both {a_dir} and {b_dir} (ids are file names up to the first dot)")
    chosen = _chosen_ids(common, ids, pairs, np.random.default_rng([int(seed), 1]))
    clips = []
    for clip in chosen:
        text = clip_text(texts_dir, clip) if texts_dir is not None else ""
        if need_text and not text:
            raise ParameterError(f"no text for clip {clip!r} in {texts_dir} (the text question needs one per clip)")
        clips.append(StudyClip(clip, a_files[clip], b_files[clip], gt_files.get(clip),
                               clip_music(music, clip) if music is not None else None, text))
    return clips
