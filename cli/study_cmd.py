"""``motionkit study``: a blinded side-by-side user study as two commands, ``make`` and ``score``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .render_cmd import VIEW_CHOICES


def _questions(ctx, param, value):
    from motionkit import ParameterError
    from motionkit.study import parse_questions

    try:
        return parse_questions(value)
    except ParameterError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


@click.group("study")
def study() -> None:
    """Blinded user studies: render side-by-side videos into a page, score the raters' answers.

    \b
    motionkit study make --a mcm/ --b tm2d/ --music music/ --texts texts/ --out study/
    motionkit study score study/key.json answers/*.json
    """


def _progress(done: int, total: int) -> None:
    """One updating line on a terminal; nothing when stderr is piped."""
    if sys.stderr.isatty():
        click.echo(f"\rrendering {done}/{total}" + ("\n" if done == total else ""), err=True, nl=False)


@study.command("make")
@click.option("--a", "a_dir", required=True, type=click.Path(file_okay=False), help="Folder of method A's .npy motions.")
@click.option("--b", "b_dir", required=True, type=click.Path(file_okay=False), help="Folder of method B's .npy motions.")
@click.option("--gt", "gt_dir", type=click.Path(file_okay=False),
              help="Ground-truth folder: the attention check's real motion and the camera's front.")
@click.option("--music", type=click.Path(), help="Music folder ({id}.wav or AIST++ {music id}.wav) or one audio file.")
@click.option("--texts", type=click.Path(file_okay=False), help="Folder of {id}.txt texts (first caption shown).")
@click.option("--questions", default="beat,text,quality", show_default=True, callback=_questions,
              help="Comma-separated: beat, text, quality, or NAME=WORDING (wording without commas).")
@click.option("--out", "-o", required=True, type=click.Path(file_okay=False), help="Study folder to create.")
@click.option("--a-name", help="Method A's name in the key and the score (default: its folder name).")
@click.option("--b-name", help="Method B's name in the key and the score (default: its folder name).")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), help="Seed of every draw (default: random; recorded).")
@click.option("--pairs", type=click.IntRange(min=1), help="Compare this many shared clips, drawn with the seed.")
@click.option("--id", "ids", multiple=True, help="Compare only this clip (repeatable).")
@click.option("--repeats", type=click.IntRange(0, 50), default=1, show_default=True, help="Pairs shown twice.")
@click.option("--catches", type=click.IntRange(0, 50), default=1, show_default=True,
              help="Attention checks: a real motion against the same motion frozen.")
@click.option("--fps", type=float, default=20.0, show_default=True, help="Frame rate of the motion files.")
@click.option("--input", "input_kind", type=click.Choice(["auto", "hml263", "joints"]), default="auto",
              show_default=True, help="What the files hold (auto: by shape).")
@click.option("--seconds", type=click.FloatRange(0, 600, min_open=True), default=20.0, show_default=True,
              help="Longest video (both motions of a pair are cut to their common length).")
@click.option("--view", type=click.Choice(VIEW_CHOICES), default="iso", show_default=True, help="Camera preset.")
@click.option("--size", type=click.IntRange(64, 1024), default=320, show_default=True, help="Pixels per panel.")
@click.option("--music-offset", type=float, default=0.0, show_default=True, help="Music time (s) at the first frame.")
@click.option("--title", default="Which motion is better?", show_default=True, help="Heading of the page.")
@click.option("--no-require-watch", "require_watch", flag_value=False, default=True,
              help="Let raters answer before the video has played to its end.")
@click.option("--overwrite", is_flag=True, help="Replace OUT if it is an earlier study folder.")
def make(a_dir, b_dir, gt_dir, music, texts, questions, out, a_name, b_name, seed, pairs, ids, repeats, catches, fps,
         input_kind, seconds, view, size, music_offset, title, require_watch, overwrite):
    """Render blinded side-by-side videos of two methods and write the study page and its key.

    Raters get OUT/page/ (open index.html, type a rater code, answer, download the answers);
    OUT/key.json, which says which method is on which side, stays with you.
    """
    from motionkit.study import make_study

    names = {k: v for k, v in (("a", a_name), ("b", b_name)) if v}
    folder = make_study(out, a_dir, b_dir, questions=questions, gt=gt_dir, music=music, texts=texts, names=names,
                        seed=seed, fps=fps, input_kind=input_kind, seconds=seconds, view=view, size=size,
                        music_offset=music_offset, repeats=repeats, catches=catches, pairs=pairs, ids=ids,
                        title=title, require_watch=require_watch, overwrite=overwrite, progress=_progress)
    kinds = [t.kind for t in folder.plan.trials]
    catches = kinds.count("catch")
    click.echo(f"wrote {folder.out}: {len(kinds)} comparisons ({kinds.count('pair')} pairs, "
               f"{kinds.count('repeat')} repeated, {catches} attention check{'' if catches == 1 else 's'}), "
               f"study {folder.plan.study_id}, seed {folder.plan.seed}", err=True)
    click.echo(f"give the raters: {folder.page.parent}/   keep: {folder.key}", err=True)


def _answers_files(items) -> list:
    files = []
    for item in map(Path, items):
        if item.is_dir():
            files += sorted(item.glob("*.json"))
        elif item.exists() or item.is_symlink():
            files.append(item)
        else:
            raise click.ClickException(f"answers file not found: {item}")
    if not files:
        raise click.ClickException("no answers file (*.json) given")
    return files


@study.command("score")
@click.argument("key", type=click.Path(dir_okay=False))
@click.argument("answers", nargs=-1, required=True, type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["table", "json", "csv", "html"]), default="table",
              show_default=True, help="html: a self-contained report, written to --out.")
@click.option("--out", "-o", type=click.Path(dir_okay=False), help="Write the result here instead of printing it.")
@click.option("--confidence", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=0.95,
              show_default=True, help="Level of the binomial intervals.")
@click.option("--ci", "ci_method", type=click.Choice(["exact", "wilson"]), default="exact", show_default=True,
              help="Clopper-Pearson (exact) or Wilson score interval.")
@click.option("--min-consistency", type=click.FloatRange(0, 1), default=None,
              help="Also exclude raters whose answers on the repeated pairs agree less than this share.")
@click.option("--skip-invalid", is_flag=True, help="Count invalid answers files as excluded instead of failing.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
def score(key, answers, fmt, out, confidence, ci_method, min_consistency, skip_invalid, overwrite):
    """Win rates per question with binomial intervals and sign tests, from KEY and the raters' ANSWERS
    (files, or folders of *.json)."""
    from motionkit.io import save_text
    from motionkit.study import format_score, score_study

    from .output_paths import checked_output

    if fmt == "html" and out is None:
        raise click.ClickException("--format html writes a file: give --out score.html")
    path = checked_output(out, overwrite=overwrite) if out is not None else None
    result = score_study(key, _answers_files(answers), confidence=confidence, ci_method=ci_method,
                         min_consistency=min_consistency, skip_invalid=skip_invalid)
    text = format_score(result, fmt)
    if path is None:
        return click.echo(text)
    save_text(path, text if text.endswith("\n") else text + "\n")
    click.echo(f"wrote {path}", err=True)
