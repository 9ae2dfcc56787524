"""``motionkit eval``: dance metrics (AIST++ protocols), text-to-motion metrics and co-speech metrics.

Dance metrics score a folder of generated dances (``--pred``) against a
reference folder (``--gt``) and music (``--music``) with
:func:`motionkit.evaluation.dance.evaluate_dance`; text-to-motion metrics score
cached evaluator embeddings (``--embeddings``) with
:func:`motionkit.evaluation.t2m.evaluate_embeddings`; ``--task speech`` scores
co-speech motion on the BEAT2 protocol with
:func:`motionkit.evaluation.speech.evaluate_speech`.  All print the same result
layout through :func:`motionkit.report.render`.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import click

from motionkit.evaluation.dance_metrics import DANCE_METRICS
from motionkit.evaluation.dance_protocol import PROTOCOLS
from motionkit.evaluation.speech_protocol import SPEECH_FIXES
from motionkit.report import render

from .options import POSITIVE
from .output_paths import checked_output

#: Derived from the registry: a new dance metric needs no edit here.
DANCE_CHOICES = (*DANCE_METRICS, "all")
T2M_CHOICES = ("r_precision", "matching_score", "fid", "diversity", "multimodality", "t2m")
#: ``motionkit.evaluation.speech.SPEECH_METRICS`` (not imported here: it would import the scorer).
SPEECH_CHOICES = ("fgd", "bc", "l1div", "srgr", "face_mse", "face_lvd")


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


def _speech(metrics, pred, gt, speech, fps, gt_split, fgd_weights, mean_vel, body_model, semantic, fixes,
            device, fmt) -> dict:
    if pred is None:
        raise click.ClickException("co-speech metrics need --pred DIR (.npz SMPL-X or .npy joints per clip)")
    wrong = [name for name in metrics if name not in SPEECH_CHOICES + ("all",)]
    if wrong:
        raise click.UsageError(f"--task speech scores {', '.join(SPEECH_CHOICES)}; not {', '.join(wrong)}")
    from motionkit.evaluation.speech import evaluate_speech

    chosen = "all" if not metrics or "all" in metrics else list(metrics)
    return evaluate_speech(pred, gt_dir=gt, audio_dir=speech, metrics=chosen, fgd_weights=fgd_weights,
                           mean_velocity=mean_vel, body_model=body_model, semantic_dir=semantic,
                           split=gt_split or "test", fps=fps, fixes=fixes, device=device,
                           details=fmt == "html")


def _emit(text: str, out) -> None:
    """The rendered result on stdout, or in ``out`` (atomically; ``out`` was checked before the scoring)."""
    if out is None:
        return click.echo(text)
    from motionkit.io import save_text

    save_text(out, text.rstrip("\n") + "\n")
    click.echo(f"wrote {out}", err=True)


def _write_speech_report(out, result) -> None:
    from motionkit.viz.html_report import write_html_report
    from motionkit.viz.speech_beats_plot import plot_speech_beats

    details = result.pop("details", {})
    figures = {clip: [plot_speech_beats(detail, title=clip)] for clip, detail in details.items()}
    write_html_report(out, result, figures=figures, title="motionkit co-speech evaluation report")


_SPEECH_OPTIONS = [
    click.option("--task", type=click.Choice(["dance", "t2m", "speech"]), default=None,
                 help="What to score [default: t2m with --embeddings, else dance]. speech: BEAT2 / EMAGE metrics "
                      "(docs/cospeech_metrics.md)."),
    click.option("--audio", "speech", type=click.Path(file_okay=False),
                 help="speech: folder of {clip}.wav speech [default: GT/wave16k of a BEAT2 --gt]."),
    click.option("--fgd-weights", type=click.Path(dir_okay=False), help="speech: EMAGE's AESKConv_240_100.bin."),
    click.option("--mean-vel", type=click.Path(dir_okay=False),
                 help="speech: mean_vel_smplxflame_30.npy (BC's per-joint speed scale)."),
    click.option("--body-model", type=click.Path(dir_okay=False),
                 help="speech: SMPLX_NEUTRAL_2020.npz (positions of .npz predictions, face vertices)."),
    click.option("--semantic", type=click.Path(file_okay=False),
                 help="speech: BEAT semantic labels {clip}.txt for SRGR [default: GT/sem]."),
    click.option("--fix", "fixes", multiple=True, type=click.Choice(sorted(SPEECH_FIXES)),
                 help="speech: remove one reference quirk (repeatable; docs/cospeech_metrics.md)."),
    click.option("--device", default="cpu", show_default=True, help="speech: torch device of the FGD encoder."),
]


def _with_speech_options(command):
    for option in reversed(_SPEECH_OPTIONS):
        command = option(command)
    return command


@click.command("eval")
@click.option(
    "--metric",
    "metrics",
    multiple=True,
    type=click.Choice(DANCE_CHOICES + T2M_CHOICES + SPEECH_CHOICES),
    help=f"Metric to compute (repeatable). Dance: {', '.join(DANCE_CHOICES)} (default all). "
    "Text-to-motion (with --embeddings): r_precision, matching_score, fid, diversity, multimodality, t2m. "
    f"Co-speech (--task speech): {', '.join(SPEECH_CHOICES)}, all.",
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
@_with_speech_options
def eval_command(metrics, pred, gt, music, fps, protocol, input_kind, gt_split, embeddings, seed, replications, fmt,
                 out, overwrite, task, speech, fgd_weights, mean_vel, body_model, semantic, fixes, device):
    """Score generated motion: AIST++ dance metrics, text-to-motion metrics or co-speech metrics.

    \b
    Dance (AIST++):  motionkit eval --pred out/ --gt aist_converted/ --music aist/music/
    Text-to-motion:  motionkit eval --embeddings embeddings.npz --metric t2m
    Co-speech:       motionkit eval --task speech --pred out/ --gt beat_english_v2.0.0/ \\
                       --body-model SMPLX_NEUTRAL_2020.npz --fgd-weights AESKConv_240_100.bin
    """
    if fmt == "html" and out is None:
        raise click.ClickException("--format html writes a file: give --out report.html")
    if out is not None:
        out = checked_output(out, overwrite=overwrite)  # before the (long) scoring
    if task == "speech":
        if music is not None or embeddings is not None:
            raise click.UsageError("--task speech reads speech with --audio DIR; --music and --embeddings are for "
                                   "dance and text-to-motion")
        result = _speech(metrics, pred, gt, speech, fps, gt_split, fgd_weights, mean_vel, body_model, semantic,
                         fixes, device, fmt)
        if fmt == "html":
            _write_speech_report(out, result)
            return click.echo(f"wrote {out}", err=True)
        return _emit(render(result, fmt), out)
    speech_given = [name for name, value in (("--audio", speech), ("--fgd-weights", fgd_weights),
                                             ("--mean-vel", mean_vel), ("--body-model", body_model),
                                             ("--semantic", semantic), ("--fix", fixes)) if value]
    if speech_given:
        raise click.UsageError(f"{', '.join(speech_given)} belong to --task speech")
    chosen = list(metrics)
    if any(name in SPEECH_CHOICES for name in chosen):
        raise click.UsageError(f"{', '.join(n for n in chosen if n in SPEECH_CHOICES)}: co-speech metrics need "
                               "--task speech")
    t2m_chosen = [m for m in chosen if m in T2M_CHOICES]
    dance_chosen = [m for m in chosen if m in DANCE_CHOICES]
    if t2m_chosen and dance_chosen:
        raise click.ClickException("choose either dance metrics or text-to-motion metrics, not both in one call")
    if embeddings is not None and pred is not None:
        raise click.ClickException("give either --embeddings (text-to-motion) or --pred (dance), not both")
    if task == "dance" and (embeddings is not None or t2m_chosen):
        raise click.UsageError("--task dance scores --pred dances, not text-to-motion embeddings")
    if task == "t2m" or t2m_chosen or (embeddings is not None and not dance_chosen):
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
    _emit(render(result, fmt), out)
    if result.get("info", {}).get("static_predictions"):  # also on the terminal, not only in info
        click.echo(f"warning: {result['info']['static_predictions']}", err=True)
