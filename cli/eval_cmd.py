"""``motionkit eval``: dance metrics (AIST++ protocols) and text-to-motion metrics.

Dance metrics score a folder of generated dances (``--pred``) against a
reference folder (``--gt``) and music (``--music``) with
:func:`motionkit.evaluation.dance.evaluate_dance`; text-to-motion metrics score
cached evaluator embeddings (``--embeddings``) with
:func:`motionkit.evaluation.t2m.evaluate_embeddings`.  Both print the same
result layout through :func:`motionkit.report.render`.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import click

from motionkit.evaluation.dance_metrics import DANCE_METRICS
from motionkit.evaluation.dance_protocol import PROTOCOLS
from motionkit.report import render

from .options import POSITIVE
from .output_paths import checked_output

#: Derived from the registry: a new dance metric needs no edit here.
DANCE_CHOICES = (*DANCE_METRICS, "all")
T2M_CHOICES = ("r_precision", "matching_score", "fid", "diversity", "multimodality", "t2m")


def _t2m(embeddings, metrics, seed, replications) -> dict:
    if embeddings is None:
        raise click.ClickException("text-to-motion metrics need --embeddings FILE.npz (cached evaluator embeddings)")
    if not os.path.lexists(embeddings):  # anything else is named by the reader (a FIFO is not "not found")
        raise click.ClickException(f"embeddings file not found: {embeddings}")
    from motionkit.evaluation.t2m import evaluate_embeddings

    return evaluate_embeddings(
        embeddings, metrics=metrics or None, seed=0 if seed is None else seed, replications=replications
    )


def _dance(metrics, pred, gt, music, fps, protocol, input_kind, gt_split) -> dict:
    if pred is None:
        raise click.ClickException("dance metrics need --pred DIR (a folder of .npy predictions)")
    from motionkit.evaluation.dance import evaluate_dance, reference_paths

    pred_count = len(list(Path(pred).glob("*.npy"))) if Path(pred).is_dir() else 0
    chosen = list(metrics) or ["all"]
    needs_bank = "all" in chosen or any(DANCE_METRICS[name].needs_bank for name in chosen)
    bank_count = len(reference_paths(gt, split=gt_split)) if gt is not None and needs_bank else 0
    stderr = sys.stderr
    # A bar only on a terminal: piped output (json / csv) stays clean.
    bar_context = (
        click.progressbar(length=pred_count + bank_count, label="scoring", file=stderr)
        if stderr.isatty()
        else contextlib.nullcontext(None)
    )
    with bar_context as bar:
        return evaluate_dance(
            pred,
            gt_dir=gt,
            music_dir=music,
            metrics=chosen,
            protocol=protocol,
            fps=fps,
            input_kind=input_kind,
            gt_split=gt_split,
            progress=None if bar is None else bar.update,
        )


@click.command("eval")
@click.option(
    "--metric",
    "metrics",
    multiple=True,
    type=click.Choice(DANCE_CHOICES + T2M_CHOICES),
    help=f"Metric to compute (repeatable). Dance: {', '.join(DANCE_CHOICES)} (default all). "
    "Text-to-motion (with --embeddings): r_precision, matching_score, fid, diversity, multimodality, t2m.",
)
@click.option(
    "--pred", type=click.Path(file_okay=False), help="Folder of generated dances (.npy: (T,263) or (T,22|24,3))."
)
@click.option(
    "--gt", type=click.Path(file_okay=False), help="Converted AIST++ folder (joints60/) or folder of 60-FPS joints."
)
@click.option(
    "--music", type=click.Path(file_okay=False), help="Folder of .wav music or 60-FPS beat files (.npy/.txt)."
)
@click.option("--fps", type=POSITIVE, default=20.0, show_default=True, help="Frame rate of the predictions.")
@click.option(
    "--protocol",
    type=click.Choice(PROTOCOLS),
    default="bailando",
    show_default=True,
    help="Dance protocol: frames scored, zero-start, BAS variant, PFC windows (docs/dance_metrics.md).",
)
@click.option(
    "--input",
    "input_kind",
    type=click.Choice(["auto", "hml263", "joints"]),
    default="auto",
    show_default=True,
    help="What the prediction files hold (auto: by shape).",
)
@click.option(
    "--gt-split", default=None, help="Restrict the reference bank to split lists of --gt (e.g. test, test+val)."
)
@click.option(
    "--embeddings", type=click.Path(dir_okay=False), help="Cached text-to-motion evaluator embeddings (.npz)."
)
@click.option(
    "--seed",
    type=int,
    default=None,
    help="Seed of the sampled text-to-motion metrics (default 0); dance metrics are deterministic.",
)
@click.option(
    "--replications", type=int, default=1, show_default=True, help="Replications of the text-to-motion metrics."
)
@click.option("--format", "fmt", type=click.Choice(["table", "json", "csv", "html"]), default="table", show_default=True,
              help="html: a self-contained report with plots, written to --out.")
@click.option("--out", type=click.Path(dir_okay=False),
              help="Write the result (any --format) to this file instead of stdout; required for html.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
def eval_command(metrics, pred, gt, music, fps, protocol, input_kind, gt_split, embeddings, seed, replications, fmt,
                 out, overwrite):
    """Score generated motion: AIST++ dance metrics or text-to-motion metrics.

    \b
    Dance (AIST++):  motionkit eval --pred out/ --gt aist_converted/ --music aist/music/
    Text-to-motion:  motionkit eval --embeddings embeddings.npz --metric t2m
    """
    if fmt == "html" and out is None:
        raise click.ClickException("--format html writes a file: give --out report.html")
    if out is not None:
        out = checked_output(out, overwrite=overwrite)  # before the (long) scoring
    chosen = list(metrics)
    t2m_chosen = [m for m in chosen if m in T2M_CHOICES]
    dance_chosen = [m for m in chosen if m in DANCE_CHOICES]
    if t2m_chosen and dance_chosen:
        raise click.ClickException("choose either dance metrics or text-to-motion metrics, not both in one call")
    if embeddings is not None and pred is not None:
        raise click.ClickException("give either --embeddings (text-to-motion) or --pred (dance), not both")
    if t2m_chosen or (embeddings is not None and not dance_chosen):
        result = _t2m(embeddings, t2m_chosen, seed, replications)
    else:
        if "all" in dance_chosen:
            dance_chosen = ["all"]
        result = _dance(dance_chosen, pred, gt, music, fps, protocol, input_kind, gt_split)
    if fmt == "html":
        from motionkit.viz.html_report import write_html_report

        write_html_report(out, result, pred_dir=pred, music_dir=music, fps=fps, protocol=protocol,
                          input_kind=input_kind)
        return click.echo(f"wrote {out}", err=True)
    if out is not None:
        from motionkit.io import save_text

        save_text(out, render(result, fmt).rstrip("\n") + "\n")
        click.echo(f"wrote {out}", err=True)
    else:
        click.echo(render(result, fmt))
    if result.get("info", {}).get("static_predictions"):  # also on the terminal, not only in info
        click.echo(f"warning: {result['info']['static_predictions']}", err=True)
