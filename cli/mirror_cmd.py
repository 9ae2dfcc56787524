"""``motionkit features mirror IN OUT``: left/right mirrored copies of a folder of motions and captions."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

from motionkit.io import load_npy, save_npy, save_text


def _mirror_array(array: np.ndarray, hands: str) -> np.ndarray:
    from motionkit.features.mirror import mirror_features, mirror_hml263, mirror_joints

    if array.ndim == 2 and array.shape[1] == 263:
        return mirror_hml263(array)
    if array.ndim == 2 and array.shape[1] in (251, 623):
        # KIT-ML / body + hands features: their skeleton's own left/right pairs (fingers to the same finger).
        return mirror_features(array)
    if array.ndim == 3 and array.shape[2] == 3 and array.shape[1] >= 22:
        return mirror_joints(array, hands=hands)
    raise click.ClickException(f"expected (T, J >= 22, 3) joints or (T, 263 / 251 / 623) features, got {array.shape}")


def _mirror_file(source: Path, target: Path, hands: str) -> None:
    from motionkit.features.mirror import mirror_caption

    if source.suffix == ".txt":
        text = source.read_bytes()
        if len(text) > 1 << 20:
            raise click.ClickException("caption file larger than 1 MiB")
        save_text(target, mirror_caption(text.decode("utf-8")))
    else:
        save_npy(target, _mirror_array(load_npy(source), hands))


@click.command("mirror")
@click.argument("in_dir", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--prefix", default="M", show_default=True, help="Prefix of the mirrored file names (HumanML3D: M).")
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
    sources = sorted(p for p in source_dir.iterdir()
                     if p.suffix in (".npy", ".txt") and p.is_file() and not p.is_symlink())
    if not sources:
        raise click.ClickException(f"no .npy or .txt files in {source_dir}")
    target_dir.mkdir(parents=True, exist_ok=True)
    failures, skipped = [], 0
    for source in sources:
        target = target_dir / f"{prefix}{source.name}"
        if target.exists() and not overwrite:
            skipped += 1
            continue
        try:
            _mirror_file(source, target, "fixed" if fix_hands else "humanml3d")
        except Exception as error:  # reported per file; the other files still convert
            failures.append((source.name, getattr(error, "message", None) or f"{type(error).__name__}: {error}"))
    click.echo(f"{len(sources) - skipped - len(failures)} mirrored, {skipped} already done, "
               f"{len(failures)} failed", err=True)
    for name, error in failures:
        click.echo(f"  {name}: {error}", err=True)
    if failures:
        sys.exit(1)
