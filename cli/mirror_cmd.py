"""``motionkit features mirror IN OUT``: left/right mirrored copies of a folder of motions and captions."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
import numpy as np

from motionkit import MotionkitError
from motionkit.io import load_npy, read_text_file, save_npy, save_text


def _mirror_array(array: np.ndarray, hands: str) -> np.ndarray:
    """The mirrored motion; NaN, values beyond 1e5 m, no frames and overflowing results are refused."""
    from motionkit.features.bounds import finite_result, valid_motion
    from motionkit.features.mirror import mirror_features, mirror_hml263, mirror_joints
    from motionkit.util import valid_features

    if array.ndim == 2 and array.shape[1] == 263:
        features = valid_features(array, name="features", batched=False)
        if len(features) < 2:  # the mirror of T frames of features has T - 1
            raise click.ClickException(f"features need at least 2 frames to mirror, got {len(features)}")
        return finite_result(mirror_hml263(features), "the mirrored features")
    if array.ndim == 2 and array.shape[1] in (251, 623):
        # KIT-ML / body + hands features: their skeleton's own left/right pairs (fingers to the same finger).
        features = valid_features(array, dim=array.shape[1], name="features", batched=False)
        return finite_result(mirror_features(features), "the mirrored features")
    if array.ndim == 3 and array.shape[2] == 3 and array.shape[1] >= 22:
        return mirror_joints(valid_motion(array, name="joints", min_joints=22, min_frames=1), hands=hands)
    raise click.ClickException(f"expected (T, J >= 22, 3) joints or (T, 263 / 251 / 623) features, got {array.shape}")


def _mirror_file(source: Path, target: Path, hands: str) -> None:
    from motionkit.features.mirror import mirror_caption

    if source.suffix == ".txt":  # regular files only (a FIFO or /dev/zero is a failure that says so)
        save_text(target, mirror_caption(read_text_file(source, max_bytes=1 << 20)))
    else:
        save_npy(target, _mirror_array(load_npy(source), hands))


def _plain_prefix(ctx, param, value: str) -> str:
    # A prefix is glued to file names inside OUT_DIR: "../../" would write outside it.
    if any(sep in value for sep in ("/", "\\", os.sep)) or "\0" in value:
        raise click.BadParameter(f"{value!r} must be a plain file-name prefix (no '/' or '\\')")
    return value


@click.command("mirror")
@click.argument("in_dir", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--prefix", default="M", show_default=True, callback=_plain_prefix,
              help="Prefix of the mirrored file names (HumanML3D: M); no folder parts.")
@click.option("--fix-hands", is_flag=True, help="Pair finger k with finger k for 52-joint files.")
@click.option("--overwrite", is_flag=True, help="Redo files that already exist in OUT_DIR.")
def mirror(in_dir, out_dir, prefix, fix_hands, overwrite) -> None:
    """Mirror every .npy (joints (T, J, 3) or 263 / 251 / 623 features) and .txt (captions) of IN_DIR into OUT_DIR.

    Joints: x negated, left/right joints exchanged (HumanML3D's swap_left_right).
    Features: decoded, mirrored and re-encoded (one frame shorter). Captions:
    the words left/right and clockwise/counterclockwise exchanged.
    """
    source_dir, target_dir = Path(in_dir), Path(out_dir)
    if source_dir.resolve() == target_dir.resolve() and not prefix:
        raise click.ClickException("OUT_DIR must differ from IN_DIR when --prefix is empty")
    # Every entry named *.npy / *.txt is an input: a link is followed, and a FIFO, a device or a
    # folder is a failure that names it (they are not skipped without a word).
    sources = sorted(p for p in source_dir.iterdir() if p.suffix in (".npy", ".txt"))
    if not sources:
        raise click.ClickException(f"no .npy or .txt files in {source_dir}")
    target_dir.mkdir(parents=True, exist_ok=True)
    failures, skipped = [], 0
    for source in sources:
        target = target_dir / f"{prefix}{source.name}"
        if target.is_symlink():
            failures.append((source.name, f"{target} is a symbolic link; refusing to write through it"))
            continue
        if target.exists() and not overwrite:
            skipped += 1
            continue
        try:
            _mirror_file(source, target, "fixed" if fix_hands else "humanml3d")
        except click.ClickException as error:  # reported per file; the other files still convert
            failures.append((source.name, error.message))
        except MotionkitError as error:
            failures.append((source.name, str(error)))
        except Exception as error:
            failures.append((source.name, f"{type(error).__name__}: {error}"))
    click.echo(f"{len(sources) - skipped - len(failures)} mirrored, {skipped} already done, "
               f"{len(failures)} failed", err=True)
    for name, error in failures:
        click.echo(f"  {name}: {error}", err=True)
    if failures:
        sys.exit(1)
