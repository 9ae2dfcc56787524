"""The ``mcm`` console script: ``mcm train`` and ``mcm sample``."""

from __future__ import annotations

from pathlib import Path

import click

from motionkit_cli.entry import MotionkitGroup, run_entry_point
from motionkit_cli.options import FINITE
from motionkit_cli.output_paths import checked_output, checked_output_folder

#: Counts on the command line: 0 or less is a usage error (exit 2), not silently "the config's".
_COUNT = click.IntRange(min=1)


def _echo(message: str) -> None:
    click.echo(message, err=True)


def _frames_option(ctx, param, value):
    from motionkit.io import max_input_frames

    if value is not None and value > max_input_frames():
        raise click.BadParameter(f"{value} is more than the frame limit {max_input_frames()} (MOTIONKIT_MAX_FRAMES)")
    return value


@click.group(cls=MotionkitGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="motionkit-mcm", prog_name="mcm")
def cli() -> None:
    """MCM text-to-motion and audio-controlled motion on motionkit's converted folders."""


@cli.command("train")
@click.option("--data", "data_dir", required=True, type=click.Path(exists=True, file_okay=False), help="Converted folder (motionkit convert / motionkit demo).")
@click.option("--stage", type=click.Choice(["text", "control"]), required=True, help="text: main branch; control: audio branch on a text checkpoint.")
@click.option("--config", "config_name", default="tiny", show_default=True, help="Preset (tiny, paper) or a .json file.")
@click.option("--init", "init_checkpoint", type=click.Path(exists=True, dir_okay=False), help="Text-stage checkpoint the control stage starts from.")
@click.option("--out", "out_path", type=click.Path(dir_okay=False), help="Checkpoint to write [default: mcm_<stage>.pt].")
@click.option("--overwrite", is_flag=True, help="Replace --out (and its log) if they exist; --resume continues in place.")
@click.option("--steps", type=_COUNT, help="Optimiser steps [default: the config's].")
@click.option("--batch-size", type=_COUNT, help="Batch size [default: the config's].")
@click.option("--text-encoder", type=click.Choice(["minilm", "clip", "hashing"]), help="Override the config's text encoder (text stage).")
@click.option("--clip-weights", help="open-clip weights (file or cached tag) for --text-encoder clip.")
@click.option("--device", default="cpu", show_default=True)
@click.option("--seed", type=click.IntRange(min=0), help="Seed [default: the config's].")
@click.option("--allow-missing-text", is_flag=True, help="Clips without texts/{id}.txt get an empty caption.")
@click.option("--single-branch", is_flag=True, help="Control stage ablation: train the main branch with the audio projection at its input, no control branch.")
@click.option("--precision", type=click.Choice(["fp32", "bf16", "fp16"]), help="Autocast precision [default: the config's].")
@click.option("--grad-accum", type=_COUNT, help="Micro-batches per optimiser step (the batch size stays the global batch).")
@click.option("--save-every", type=click.IntRange(min=0), help="Write the checkpoint every N steps, 0: at the end only [default: the config's].")
@click.option("--resume", type=click.Path(exists=True, dir_okay=False), help="Continue a run from its checkpoint (weights, optimiser, data order); --steps is the total.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False), help="JSON-lines training log [default: OUT with .jsonl].")
def train_command(data_dir, stage, config_name, init_checkpoint, out_path, overwrite, steps, batch_size, text_encoder,
                  clip_weights, device, seed, allow_missing_text, single_branch, precision, grad_accum, save_every,
                  resume, log_path):
    """Train one stage and write a checkpoint.

    Several GPUs: `torchrun --nproc_per_node N -m mcm.cli train ...` (DDP; the
    batch size is the global batch, split over the processes).
    """
    from .config import load_config
    from .text import get_text_encoder
    from .train import train

    try:
        config = load_config(config_name)
    except ValueError as error:
        raise click.ClickException(str(error)) from None
    out_path, log_path = _train_outputs(stage, out_path, log_path, resume, overwrite)
    changes = {"precision": precision, "grad_accum": grad_accum, "save_every": save_every, "text_encoder": text_encoder,
               "batch_size_text": batch_size, "batch_size_control": batch_size}
    try:
        config = config.replace(**{key: value for key, value in changes.items() if value is not None})
    except ValueError as error:
        raise click.ClickException(str(error)) from None
    if single_branch:
        if stage != "control":
            raise click.ClickException("--single-branch is a control-stage option")
        config = config.replace(single_branch=True)
    if stage == "control" and not init_checkpoint and not resume:
        raise click.ClickException("--stage control needs --init <text-stage checkpoint>")
    encoder = None
    if stage == "text" and config.text_encoder == "clip":
        encoder = get_text_encoder("clip", pretrained=clip_weights, device=device)
    try:
        result = train(
            data_dir,
            stage=stage,
            out=out_path,
            config=config,
            init_checkpoint=init_checkpoint,
            steps=steps,
            text_encoder=encoder,
            device=device,
            seed=seed,
            log=_echo,
            allow_missing_text=allow_missing_text,
            resume=resume,
            log_path=log_path,
        )
    except (ValueError, ImportError, FileNotFoundError) as error:
        raise click.ClickException(str(error)) from None
    if result.trainer.rank != 0:
        return
    first, last = result.losses[0], sum(result.losses[-10:]) / len(result.losses[-10:])
    _echo(f"wrote {result.checkpoint} ({len(result.losses)} steps, loss {first:.4f} -> {last:.4f})")


def _train_outputs(stage, out_path, log_path, resume, overwrite):
    """The checkpoint and log paths of ``mcm train`` under the one output rule.

    ``--resume X --out X`` continues a run in its own files (the log is
    appended); otherwise existing files need ``--overwrite`` (the old log is
    then started afresh), and symbolic links are never written through.
    """
    out_path = Path(out_path or f"mcm_{stage}.pt")
    log_path = Path(log_path) if log_path else out_path.with_suffix(".jsonl")
    in_place = resume is not None and out_path.exists() and out_path.resolve() == Path(resume).resolve()
    checked_output(out_path, overwrite=overwrite or in_place)
    checked_output(log_path, overwrite=overwrite or resume is not None)
    if overwrite and resume is None and log_path.exists():
        log_path.unlink()
    return out_path, log_path


@cli.command("sample")
@click.option("--checkpoint", required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--text", "texts", multiple=True, required=True, help="Caption; repeat for several.")
@click.option("--audio", type=click.Path(exists=True, dir_okay=False), help="Audio: FILE.wav (motionkit's 35-d recipe) or FEATS.npy (T, A) rows at 20 FPS.")
@click.option("--frames", type=_COUNT, callback=_frames_option, help="Frames at 20 FPS, any length [default: the whole audio, else the config's max_frames].")
@click.option("--window", type=_COUNT, help="Frames per window of long samples [default and max: the config's max_frames].")
@click.option("--overlap", type=click.IntRange(min=0), help="Frames shared by consecutive windows, in-painted at every step [default: window // 2].")
@click.option("--blend", type=click.Choice(["copy", "linear"]), default="copy", show_default=True, help="In-painting of the overlap: EDGE's copy, or a linear fade-out of the previous window.")
@click.option("--num-samples", type=_COUNT, default=1, show_default=True, help="Motions per caption.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option("--overwrite", is_flag=True, help="Replace OUT/samples.json and sample files of the same names.")
@click.option("--sampler", type=click.Choice(["ddpm", "ddim"]), help="[default: the config's]")
@click.option("--steps", type=_COUNT, help="DDIM steps [default: the config's].")
@click.option("--guidance-text", type=FINITE, help="Classifier-free guidance on text (1 = off).")
@click.option("--guidance-audio", type=FINITE, help="Classifier-free guidance on audio (1 = off).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--device", default="cpu", show_default=True)
@click.option("--clip-weights", help="open-clip weights for a checkpoint trained with CLIP.")
@click.option("--name", help="File stem [default: the audio file's stem, else 'sample'].")
def sample_command(checkpoint, texts, audio, frames, window, overlap, blend, num_samples, out_dir, overwrite, sampler,
                   steps, guidance_text, guidance_audio, seed, device, clip_weights, name):
    """Sample motions: OUT/NAME.npy (one motion) or OUT/NAME_000.npy ... (T, 263) raw features, and OUT/samples.json.

    With audio, NAME defaults to the audio file's stem, so that an AIST++ clip or
    music id in it lets `motionkit eval --music DIR` find the music.  Motions
    longer than the window are sampled as overlapping windows (EDGE); the cost
    is steps x windows network evaluations.
    """
    import numpy as np
    from motionkit.io import save_json, save_npy

    from .checkpoint import load_checkpoint
    from .longform import plan_windows
    from .sample import generate, load_audio_rows

    options = {"pretrained": clip_weights} if clip_weights else {}
    out_dir = Path(out_dir)
    stem = name or (Path(audio).stem if audio else "sample")
    count = len(texts) * num_samples
    clips = [stem] if count == 1 else [f"{stem}_{index:03d}" for index in range(count)]
    checked_output_folder(out_dir, [f"{clip}.npy" for clip in clips] + ["samples.json"], overwrite=overwrite)
    try:
        loaded = load_checkpoint(checkpoint, device=device, **options)
        audio_rows = load_audio_rows(audio) if audio else None
        if frames is None:
            frames = loaded.config.max_frames if audio_rows is None else audio_rows.shape[0]
        captions = [text for text in texts for _ in range(num_samples)]
        window = window or loaded.config.max_frames
        overlap = window // 2 if overlap is None else overlap
        motions = generate(
            loaded, captions, frames=frames, audio_rows=audio_rows, sampler=sampler, steps=steps,
            guidance_text=guidance_text, guidance_audio=guidance_audio, seed=seed, device=device,
            window=window, overlap=overlap, blend=blend,
        )
        plan = plan_windows(frames, window, overlap)
    except (ValueError, ImportError, FileNotFoundError) as error:
        raise click.ClickException(str(error)) from None
    if not np.all(np.isfinite(motions)):
        raise click.ClickException("sampling produced non-finite values")
    records = []
    for clip, caption, motion in zip(clips, captions, motions):
        save_npy(out_dir / f"{clip}.npy", motion)
        records.append({"id": clip, "file": f"{clip}.npy", "caption": caption, "frames": int(motion.shape[0])})
    save_json(
        out_dir / "samples.json",
        {
            "checkpoint": str(checkpoint),
            "audio": None if audio is None else str(audio),
            "seed": seed,
            "fps": 20,
            "guidance_text": loaded.config.guidance_text if guidance_text is None else guidance_text,
            "guidance_audio": loaded.config.guidance_audio if guidance_audio is None else guidance_audio,
            "window": window,
            "overlap": overlap,
            "blend": blend,
            "windows": plan.count,
            "representation": "hml263 (raw, de-normalised with the training folder's Mean/Std)",
            "samples": records,
        },
    )
    _echo(f"wrote {len(records)} motions of {frames} frames to {out_dir}")


@cli.group("eval")
def eval_group() -> None:
    """The paper's evaluations: music-to-dance on AIST++ (aist), co-speech on BEAT2 (beat2), text-to-motion (t2m)."""


def _sampling_options(command):
    """The options ``mcm eval aist`` and ``mcm eval beat2`` share: replications, seed and sampling."""
    options = [
        click.option("--replications", default=1, show_default=True, type=_COUNT),
        click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0)),
        click.option("--window", type=_COUNT, help="Frames per window [default: the config's max_frames]."),
        click.option("--overlap", type=click.IntRange(min=0), help="Frames shared by consecutive windows [default: window // 2]."),
        click.option("--steps", type=_COUNT, help="DDIM steps [default: the config's]."),
        click.option("--guidance-text", type=FINITE),
        click.option("--guidance-audio", type=FINITE),
        click.option("--device", default="cpu", show_default=True),
    ]
    for option in reversed(options):  # decorators apply bottom-up: keep the --help order
        command = option(command)
    return command


@eval_group.command("aist")
@click.option("--data", "data_dir", required=True, type=click.Path(exists=True, file_okay=False), help="Converted AIST++ folder.")
@click.option("--checkpoint", type=click.Path(exists=True, dir_okay=False), help="Control (or text) checkpoint.")
@click.option("--ground-truth", is_flag=True, help="Score the clips' own features instead of a model (the protocol's floor).")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Samples and eval_aist.json go here.")
@click.option("--overwrite", is_flag=True, help="Replace the eval_aist.json, rep_NN/ and reference_joints60/ of an earlier run in OUT.")
@click.option("--split", "splits", multiple=True, default=("val", "test"), show_default=True, help="Split list(s) to evaluate; repeat.")
@click.option("--music", "music_dir", type=click.Path(exists=True, file_okay=False), help="AIST++ music folder (mBR0.wav ...), for BAS.")
@click.option("--caption", help="One caption for every clip [default: each clip's first texts/ caption].")
@click.option("--reference", type=click.Choice(["hml263", "joints60"]), default="hml263", show_default=True, help="Bank: the clips' features decoded like the samples, or the 60-FPS capture joints.")
@click.option("--bank", type=click.Choice(["all", "evaluated"]), default="all", show_default=True, help="Bank clips: every clip of the folder (Bailando) or the evaluated clips only.")
@_sampling_options
def eval_aist_command(data_dir, checkpoint, ground_truth, out_dir, overwrite, splits, music_dir, caption, reference, bank,
                      replications, seed, window, overlap, steps, guidance_text, guidance_audio, device):
    """Full-length dances for every clip of the splits, scored with FID_k/FID_g/Div_k/Div_g/BAS (Bailando)."""
    from . import __version__
    from .eval_aist import run_eval_aist

    if bool(checkpoint) == bool(ground_truth):
        raise click.ClickException("give exactly one of --checkpoint and --ground-truth")
    written = ["eval_aist.json", "reference_joints60", *(f"rep_{index:02d}" for index in range(replications))]
    checked_output_folder(out_dir, written, overwrite=overwrite)
    provenance = {"mcm_version": __version__, "command": "mcm eval aist"}
    try:
        sampler = _eval_sampler(data_dir, checkpoint, provenance, window=window, overlap=overlap, steps=steps,
                                guidance_text=guidance_text, guidance_audio=guidance_audio, device=device)
        report = run_eval_aist(data_dir, out_dir, sampler, splits=splits, music_dir=music_dir, caption=caption,
                               reference=reference, bank=bank, replications=replications, seed=seed,
                               provenance=provenance)
    except (ValueError, ImportError, FileNotFoundError) as error:
        raise click.ClickException(str(error)) from None
    for name, value in report["metrics"].items():
        _echo(f"{name}: {value['mean']:.4f} +- {value['ci95']:.4f}")
    _echo(f"wrote {Path(out_dir) / 'eval_aist.json'}")


def _eval_sampler(data_dir, checkpoint, provenance: dict, *, window, overlap, steps, guidance_text, guidance_audio,
                  device):
    """The sampler of ``mcm eval aist`` / ``beat2``: the checkpoint's, or the clips' own features without one.

    ``provenance`` gets the checkpoint, its stage and config and the sampling options (or says ground truth).
    """
    from .eval_aist import checkpoint_sampler, ground_truth_sampler

    if checkpoint is None:
        provenance.update(checkpoint=None, model="ground truth (the clips' own features)")
        return ground_truth_sampler(data_dir)
    from .checkpoint import load_checkpoint

    loaded = load_checkpoint(checkpoint, device=device)
    provenance.update(checkpoint=str(checkpoint), stage=loaded.meta["stage"], config=loaded.config.to_dict(),
                      sampling={"window": window or loaded.config.max_frames, "overlap": overlap,
                                "steps": steps or loaded.config.ddim_steps, "sampler": loaded.config.sampler,
                                "guidance_text": guidance_text, "guidance_audio": guidance_audio})
    return checkpoint_sampler(loaded, window=window, overlap=overlap, steps=steps, guidance_text=guidance_text,
                              guidance_audio=guidance_audio, device=device)


@eval_group.command("beat2")
@click.option("--data", "data_dir", required=True, type=click.Path(exists=True, file_okay=False), help="Converted BEAT2 folder (motionkit convert beat).")
@click.option("--checkpoint", type=click.Path(exists=True, dir_okay=False), help="Control (speech) checkpoint.")
@click.option("--ground-truth", is_flag=True, help="Score the clips' own features instead of a model (the real motion's values).")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Samples and eval_beat2.json go here.")
@click.option("--overwrite", is_flag=True, help="Replace the eval_beat2.json and rep_NN/ of an earlier run in OUT.")
@click.option("--audio", "audio_dir", type=click.Path(exists=True, file_okay=False), help="BEAT2 wave16k/ ({id}.wav speech), for BC.")
@click.option("--semantic", "semantic_dir", type=click.Path(exists=True, file_okay=False), help="BEAT2 sem/ ({id}.txt labels), for SRGR.")
@click.option("--mean-vel", "mean_velocity", type=click.Path(exists=True, dir_okay=False), help="mean_vel_smplxflame_30.npy (BC's speed scale).")
@click.option("--split", "splits", multiple=True, default=("test",), show_default=True, help="Split list(s) to evaluate; repeat.")
@click.option("--caption", help="One caption for every clip [default: each clip's first texts/ caption].")
@click.option("--fix", "fixes", multiple=True, help="Remove a reference quirk (names: motionkit eval --help).")
@_sampling_options
def eval_beat2_command(data_dir, checkpoint, ground_truth, out_dir, overwrite, audio_dir, semantic_dir, mean_velocity, splits,
                       caption, fixes, replications, seed, window, overlap, steps, guidance_text, guidance_audio, device):
    """Full-length co-speech motions for every clip of the splits, scored with BC / L1div (/ SRGR) at 30 FPS."""
    from . import __version__
    from .eval_beat2 import run_eval_beat2

    if bool(checkpoint) == bool(ground_truth):
        raise click.ClickException("give exactly one of --checkpoint and --ground-truth")
    checked_output_folder(out_dir, ["eval_beat2.json", *(f"rep_{index:02d}" for index in range(replications))],
                          overwrite=overwrite)
    provenance = {"mcm_version": __version__, "command": "mcm eval beat2"}
    try:
        sampler = _eval_sampler(data_dir, checkpoint, provenance, window=window, overlap=overlap, steps=steps,
                                guidance_text=guidance_text, guidance_audio=guidance_audio, device=device)
        report = run_eval_beat2(data_dir, out_dir, sampler, audio_dir=audio_dir, semantic_dir=semantic_dir,
                                mean_velocity=mean_velocity, splits=splits, caption=caption,
                                replications=replications, seed=seed, fixes=fixes, provenance=provenance)
    except (ValueError, ImportError, FileNotFoundError) as error:
        raise click.ClickException(str(error)) from None
    for name, value in report["metrics"].items():
        _echo(f"{name}: {value['mean']:.4f} +- {value['ci95']:.4f}")
    _echo(f"wrote {Path(out_dir) / 'eval_beat2.json'}")


@eval_group.command("t2m")
@click.option("--data", "data_dir", required=True, type=click.Path(exists=True, file_okay=False), help="HumanML3D-style folder (texts/ with word/POS tokens, test.txt).")
@click.option("--checkpoint", required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--evaluator", required=True, type=click.Path(exists=True), help="T2M evaluator: text_mot_match/model/finest.tar (or its checkpoints/t2m folder).")
@click.option("--evaluator-meta", required=True, type=click.Path(exists=True, file_okay=False), help="Folder with the evaluator's mean.npy / std.npy (Comp_v6_KLD01/meta).")
@click.option("--glove", required=True, type=click.Path(exists=True, file_okay=False), help="Folder with our_vab_data.npy / _words.pkl / _idx.pkl (read with a restricted unpickler: a list of words and a word index only).")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False), help="Report JSON.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
@click.option("--split", default="test", show_default=True)
@click.option("--replications", default=20, show_default=True, type=_COUNT)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--mm-captions", default=0, show_default=True, type=click.IntRange(min=0), help="MultiModality captions (protocol: 100); 0 leaves it out.")
@click.option("--mm-repeats", default=30, show_default=True, type=_COUNT, help="Generations per MultiModality caption.")
@click.option("--steps", type=_COUNT, help="DDIM steps [default: the config's].")
@click.option("--guidance-text", type=FINITE)
@click.option("--device", default="cpu", show_default=True)
def eval_t2m_command(data_dir, checkpoint, evaluator, evaluator_meta, glove, out_path, overwrite, split, replications,
                     seed, mm_captions, mm_repeats, steps, guidance_text, device):
    """Text-to-motion metrics (R-precision, FID, MM Dist, Diversity, MModality) with 95 % intervals."""
    from motionkit.t2m import load_evaluator, load_word_vectors

    from . import __version__
    from .checkpoint import load_checkpoint
    from .eval_t2m import checkpoint_text_sampler, run_eval_t2m

    checked_output(out_path, overwrite=overwrite)
    try:
        loaded = load_checkpoint(checkpoint, device=device)
        meta = Path(evaluator_meta)
        t2m = load_evaluator(evaluator, mean=meta / "mean.npy", std=meta / "std.npy", device=device)
        sampler = checkpoint_text_sampler(loaded, steps=steps, guidance_text=guidance_text, device=device)
        report = run_eval_t2m(
            data_dir, sampler, t2m, load_word_vectors(glove), split=split, replications=replications, seed=seed,
            mm_captions=mm_captions, mm_repeats=mm_repeats, out_path=out_path,
            provenance={"checkpoint": str(checkpoint), "config": loaded.config.to_dict(),
                        "mcm_version": __version__, "command": "mcm eval t2m"},
        )
    except (ValueError, ImportError, FileNotFoundError) as error:
        raise click.ClickException(str(error)) from None
    click.echo(report["table"])
    _echo(f"wrote {out_path}")


def main(argv=None) -> None:
    """Console-script entry point: library errors become one-line messages."""
    run_entry_point(cli, argv, prog_name="mcm")


if __name__ == "__main__":  # pragma: no cover
    main()
