"""``motionkit demo``: synthesise a small AIST++-layout corpus, convert it, print a summary.

Runs on a fresh machine with no model files and no network.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import click


@click.command("demo")
@click.option("--workdir", type=click.Path(file_okay=False),
              help="Where to write the corpus (WORKDIR/aist) and the output (WORKDIR/out); default: a new temp folder.")
@click.option("--sequences", "-n", type=click.IntRange(3, 200), default=8, show_default=True,
              help="Number of synthetic dances: one val, one test, one in the ignore list (from 4), the rest train.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the dances and durations.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
              help="Worker processes (default: CPU cores, at most 4).")
def demo(workdir, sequences, seed, jobs) -> None:
    """Make a few seeded SMPL dances with click-track music, convert them, summarise."""
    import numpy as np

    from motionkit.convert import aist_conversion, run_conversion
    from motionkit.parallel import default_jobs
    from motionkit.synthetic import make_aist_corpus

    from .convert_cmd import fail_on_errors, report_summary

    base = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="motionkit-demo-"))
    corpus = base / "aist"
    out = base / "out"
    rng = np.random.default_rng(seed)
    durations = [float(d) for d in rng.uniform(8.0, 12.0, sequences).round(1)]
    stamp = {"sequences": sequences, "seed": seed}
    stamp_path = base / "demo.json"
    if stamp_path.is_file():
        if json.loads(stamp_path.read_text(encoding="utf-8")) != stamp:
            shutil.rmtree(corpus, ignore_errors=True)  # written by an earlier demo run (its stamp says so)
            stamp_path.unlink()
    elif corpus.exists() and any(corpus.iterdir()):
        raise click.ClickException(f"{corpus} exists and was not written by motionkit demo; choose another --workdir")
    if not stamp_path.is_file():
        # every split gets a dance, so that every model repository's loader has a clip to load
        make_aist_corpus(corpus, durations=durations, seed=seed, num_ignored=1 if sequences >= 4 else 0)
        stamp_path.write_text(json.dumps(stamp), encoding="utf-8")
    click.echo(f"synthetic AIST++ corpus: {corpus} ({sequences} dances, click-track music)", err=True)
    jobs = jobs or min(4, default_jobs())
    summary = run_conversion(aist_conversion(corpus, out), jobs=jobs)
    report_summary(summary, source="aist++ (demo)")

    index = (out / "index.csv").read_text(encoding="utf-8").splitlines()
    rows = [dict(zip(index[0].split(","), line.split(","))) for line in index[1:]]
    slices = {}
    for fields in rows:
        if fields.get("kind") == "slice":
            slices[fields["sequence"]] = slices.get(fields["sequence"], 0) + 1
    click.echo(f"\n{'id':<28} {'split':<6} {'bpm':>5} {'frames':>6} {'slices':>6} {'root m/s':>8} {'contact':>7} "
               f"{'beats/s':>7}")
    for fields in rows:
        if fields.get("kind") == "slice":
            continue
        if fields["status"] != "ok":
            click.echo(f"{fields['id']:<28} {fields['split']:<6} {fields['status']}")
            continue
        feats = np.load(out / "new_joint_vecs" / f"{fields['id']}.npy")
        audio = np.load(out / "audio_features" / f"{fields['id']}.npy")
        speed = float(np.linalg.norm(feats[:, 1:3], axis=1).mean() * 20)
        click.echo(
            f"{fields['id']:<28} {fields['split']:<6} {float(fields['bpm']):>5.0f} {int(fields['frames']):>6} "
            f"{slices.get(fields['id'], 0):>6} {speed:>8.2f} {feats[:, 259:263].mean():>7.2f} {audio[:, 34].sum() / len(audio) * 20:>7.2f}"
        )
    click.echo(f"\noutput: {out}  (new_joint_vecs/, new_joints/, joints60/, texts/, audio_features/, "
               "Mean.npy, Std.npy, index.csv, manifest.json; train/val/test.txt list the training slices "
               "{id}_slice{k}, full_train/full_val/full_test.txt the whole dances)")
    from .render_cmd import demo_media

    video, report = demo_media(out, corpus / "music", base)
    click.echo(f"watch: {video}\nreport: {report}")
    fail_on_errors(summary)
