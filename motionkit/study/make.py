"""``study make``: plan a blinded study, render its videos, write the page and the key.

Output folder::

    OUT/key.json            the unblinding key (which method is on which side of every video): keep it
    OUT/README.txt          what to hand out and what to keep
    OUT/page/index.html     the page raters open (give out the page/ folder only)
    OUT/page/videos/*.mp4   the videos, under random names

The folder is built beside ``OUT`` under a temporary name and renamed into place
when complete.  An existing ``OUT`` is refused unless it is an empty folder, or
``overwrite`` is given and it is a study folder written by ``study make`` (its
``key.json`` says so).
"""

from __future__ import annotations

import datetime
import os
import secrets
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from .. import __version__
from ..exceptions import ParameterError
from ..io import save_json, save_text
from ..util import sha256_file, valid_fps, valid_int
from .answers import MAX_KEY_BYTES, read_json
from .inputs import collect_clips
from .media import frozen_copy, load_one, load_pair, pair_facing, render_both_orders
from .page import study_page
from .plan import KEY_FORMAT, StudyPlan, plan_study

__all__ = ["make_study", "StudyFolder", "study_key"]

KEY_VERSION = 1
README = """This folder is a blinded user study made by `motionkit study make`.

- page/      give this folder (and only this folder) to the raters: they open page/index.html
             in a web browser (no network or server needed), type the rater code you give them,
             answer every comparison and download their answers file;
- key.json   the unblinding key: which method is on which side of every video. Keep it away from
             the raters. Score the answers with: motionkit study score key.json answers/*.json
"""


@dataclass(frozen=True)
class StudyFolder:
    """What ``make_study`` wrote: the folder, the page, the key, the plan."""

    out: Path
    page: Path
    key: Path
    plan: StudyPlan


def _check_out(out: Path, overwrite: bool, inputs) -> None:
    if out.is_symlink():
        raise ParameterError(f"{out} is a symbolic link; refusing to write through it")
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{out} exists and is not a folder")
    resolved = out.resolve()
    for folder in (Path(i).resolve() for i in inputs if i is not None):
        if resolved == folder or folder in resolved.parents or resolved in folder.parents:
            raise ParameterError(f"the study folder {out} and the input {folder} overlap; choose another --out")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise ParameterError(f"{out} exists and is not empty (use --overwrite to replace a study folder)")
        try:
            previous = read_json(out / "key.json", max_bytes=MAX_KEY_BYTES)
        except ParameterError:
            previous = None
        if not isinstance(previous, dict) or previous.get("format") != KEY_FORMAT:
            raise ParameterError(f"{out} is not a study folder written by motionkit study make; refusing to replace it")


def _motions(plan: StudyPlan, trial, fps: float, kind: str, max_frames: int):
    """(left, right, reference) motions of a trial's first video."""
    clip = plan.clips[trial.clip]
    if trial.kind == "catch":
        source = {"gt": clip.gt, "a": clip.a, "b": clip.b}[trial.real]
        real = load_one(source, fps=fps, kind=kind, max_frames=max_frames)
        sides = {"real": real, "frozen": frozen_copy(real)}
        return sides[trial.videos[0].left], sides[trial.videos[0].right], real
    a, b = load_pair(clip.a, clip.b, fps=fps, kind=kind, max_frames=max_frames)
    reference = None if clip.gt is None else load_one(clip.gt, fps=fps, kind=kind, max_frames=max_frames)
    sides = {"a": a, "b": b}
    return sides[trial.videos[0].left], sides[trial.videos[0].right], reference


def _render_trials(plan: StudyPlan, videos: Path, options: dict, progress: Callable) -> None:
    rendered = {}
    # Repeated pairs last: their videos are copies of their originals' (the same bytes under new names).
    ordered = sorted(plan.trials, key=lambda t: t.kind == "repeat")
    for done, trial in enumerate(ordered, start=1):
        first, second = trial.videos
        if trial.kind == "repeat":
            for video in trial.videos:
                rendered[video.name] = shutil.copyfile(rendered[video.copy_of], videos / video.name)
            progress(done, len(ordered))
            continue
        left, right, reference = _motions(plan, trial, options["fps"], options["input"], options["max_frames"])
        facing = pair_facing(left, right, reference)
        outputs = render_both_orders(left, right, videos / first.name, videos / second.name, fps=options["fps"],
                                     view=options["view"], panel_pixels=options["size"], facing=facing,
                                     music=plan.clips[trial.clip].music, music_offset=options["music_offset"])
        rendered.update({first.name: outputs[0], second.name: outputs[1]})
        progress(done, len(ordered))


def study_key(plan: StudyPlan, names: dict, videos: Path) -> dict:
    """The unblinding key of a rendered study (a JSON-ready dict)."""
    trials = [{"trial": t.trial, "kind": t.kind, "clip": t.clip, "text": t.text, "repeat_of": t.repeat_of,
               "real": t.real,
               "videos": [{"file": v.file, "left": v.left, "right": v.right, "sha256": sha256_file(videos / v.name)}
                          for v in t.videos]}
              for t in plan.trials]
    clips = {c.clip: {"a": str(c.a), "b": str(c.b), "gt": None if c.gt is None else str(c.gt),
                      "music": None if c.music is None else str(c.music), "text": c.text}
             for c in plan.clips.values()}
    return {"format": KEY_FORMAT, "version": KEY_VERSION, "study_id": plan.study_id, "seed": plan.seed,
            "methods": names, "questions": [{"name": q.name, "label": q.label, "text": q.text} for q in plan.questions],
            "trials": trials, "clips": clips, "options": plan.options, "motionkit": __version__,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S")}


def _readable(folder: Path) -> None:
    """Give the staged files the modes a plain write would (mkstemp / mkdtemp make them private)."""
    mask = os.umask(0o022)
    os.umask(mask)
    for path in [folder, *folder.rglob("*")]:
        os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~mask)


def _install(staging: Path, out: Path) -> None:
    """Move the complete ``staging`` folder to ``out`` (replacing a previous study folder)."""
    if not out.exists():
        os.replace(staging, out)
        return
    if not any(out.iterdir()):
        out.rmdir()
        os.replace(staging, out)
        return
    trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.replace(out, trash / "study")
    os.replace(staging, out)
    shutil.rmtree(trash)


def _options(fps, input_kind, seconds, view, size, music_offset, require_watch, repeats, catches) -> dict:
    from ..viz.scene import VIEWS

    fps = valid_fps(fps)
    if view not in VIEWS:
        raise ParameterError(f"view must be one of {sorted(VIEWS)}, got {view!r}")
    if not (isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and 0 < seconds <= 600):
        raise ParameterError(f"seconds must be a number in (0, 600], got {seconds!r}")
    valid_int(repeats, name="repeats", minimum=0)
    valid_int(catches, name="catches", minimum=0)
    return {"fps": fps, "input": input_kind, "seconds": float(seconds), "max_frames": max(2, int(seconds * fps)),
            "view": view, "size": valid_int(size, name="size", minimum=64), "music_offset": float(music_offset),
            "require_watch": bool(require_watch), "repeats": repeats, "catches": catches}


def make_study(out, a, b, *, questions, gt=None, music=None, texts=None, names: Optional[dict] = None,
               seed: Optional[int] = None, fps: float = 20.0, input_kind: str = "auto", seconds: float = 20.0,
               view: str = "iso", size: int = 320, music_offset: float = 0.0, repeats: int = 1, catches: int = 1,
               pairs: Optional[int] = None, ids=(), title: str = "Which motion is better?",
               require_watch: bool = True, overwrite: bool = False, progress: Callable = lambda done, total: None) -> StudyFolder:
    """Make a blinded side-by-side study of the clips that methods ``a`` and ``b`` share.

    Parameters
    ----------
    out : path
        The study folder (see the module docstring).
    a, b : path
        The two methods' folders of ``.npy`` motions (:func:`motionkit.study.inputs.motion_files`).
    questions : sequence of Question
        Asked on every trial (:func:`motionkit.study.questions.parse_questions`).
    gt : path, optional
        Ground-truth folder: the attention check's real motion and the camera's front.
    music, texts : path, optional
        Music folder (or one file) and HumanML3D-style texts folder; required by the
        ``beat`` and ``text`` questions.
    names : dict, optional
        ``{"a": ..., "b": ...}`` method names for the key and the score (default: folder names).
    seed : int, optional
        Seed of every draw (default: a random one); recorded in the key.
    fps, input_kind : float, str
        Frame rate and content of the motion files (as ``motionkit render``).
    seconds : float
        Longest video; both motions of a pair are cut to their common length.
    view, size : str, int
        Camera preset and pixels per panel.
    music_offset : float
        Music time (s) at the first frame.
    repeats, catches : int
        Pairs shown twice, and attention-check trials (real against frozen motion).
    pairs : int, optional
        Compare this many clips, drawn with ``seed`` (default: all shared clips).
    ids : sequence of str
        Compare only these clips.
    title : str
        Heading of the page.
    require_watch : bool
        The page opens a trial's questions once its video has played to the end.
    overwrite : bool
        Replace ``out`` if it is an earlier study folder.
    progress : callable
        Called with ``(done, total)`` trials after each trial's videos are written.
    """
    out = Path(out)
    _check_out(out, overwrite, (a, b, gt, music, texts))
    options = _options(fps, input_kind, seconds, view, size, music_offset, require_watch, repeats, catches)
    seed = secrets.randbelow(2**31) if seed is None else seed
    need = {q.needs for q in questions}
    if "music" in need and music is None:
        raise ParameterError("the beat question needs the music: give --music")
    if "text" in need and texts is None:
        raise ParameterError("the text question needs a text per clip: give --texts")
    clips = collect_clips(a, b, gt_dir=gt, music=music, texts_dir=texts, ids=ids, pairs=pairs, seed=seed,
                          need_text="text" in need)
    plan = plan_study(clips, questions, seed=seed, repeats=repeats, catches=catches, show_text=texts is not None,
                      options={k: v for k, v in options.items() if k != "max_frames"})
    names = {"a": Path(a).name, "b": Path(b).name, "gt": None if gt is None else Path(gt).name, **(names or {})}
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        videos = staging / "page" / "videos"
        videos.mkdir(parents=True)
        _render_trials(plan, videos, options, progress)
        save_text(staging / "page" / "index.html", study_page(plan, title=title, require_watch=require_watch))
        save_json(staging / "key.json", study_key(plan, names, videos))
        save_text(staging / "README.txt", README)
        _readable(staging)
        _install(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return StudyFolder(out, out / "page" / "index.html", out / "key.json", plan)
