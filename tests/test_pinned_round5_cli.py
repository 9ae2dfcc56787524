"""Pins of the one output rule of every writing command (``cli/output_paths.py``; issues 21, 25).

The expectations are the rule as ``docs/threat_model.md`` states it: an existing target is replaced
only with ``--overwrite``, a symbolic link is never written through, a folder never replaced by a
file; each refusal is one message naming the path.
"""

from __future__ import annotations

import click
import pytest

from motionkit_cli.output_paths import checked_output, checked_output_folder


def _refusal(call, *args, **kwargs) -> str:
    with pytest.raises(click.ClickException) as error:
        call(*args, **kwargs)
    return error.value.message


def test_a_file_target(tmp_path):
    target = tmp_path / "out.bvh"
    assert checked_output(target, overwrite=False) == target  # absent: may be written
    assert checked_output(str(target), overwrite=True) == target
    target.write_text("earlier")
    assert _refusal(checked_output, target, overwrite=False) == f"{target} exists (use --overwrite to replace it)"
    assert checked_output(target, overwrite=True) == target
    assert _refusal(checked_output, tmp_path, overwrite=True) == f"{tmp_path} is a directory"
    link = tmp_path / "link.bvh"
    link.symlink_to(target)
    for overwrite in (False, True):
        assert _refusal(checked_output, link, overwrite=overwrite) == (
            f"{link} is a symbolic link; refusing to write through it")
    dangling = tmp_path / "dangling.bvh"
    dangling.symlink_to(tmp_path / "nowhere")
    assert _refusal(checked_output, dangling, overwrite=True) == (
        f"{dangling} is a symbolic link; refusing to write through it")


def test_a_folder_of_outputs(tmp_path):
    out = tmp_path / "eval"
    assert checked_output_folder(out, ["eval.json"], overwrite=False) == out  # absent folder
    out.mkdir()
    (out / "rep_00").mkdir()
    assert checked_output_folder(str(out), ["eval.json", "rep_01"], overwrite=False) == out
    assert _refusal(checked_output_folder, out, ["eval.json", "rep_00"], overwrite=False) == (
        f"{out / 'rep_00'} exists (use --overwrite to replace it)")
    assert checked_output_folder(out, ["rep_00"], overwrite=True) == out
    (out / "eval.json").symlink_to(tmp_path / "elsewhere.json")
    assert _refusal(checked_output_folder, out, ["eval.json"], overwrite=True) == (
        f"{out / 'eval.json'} is a symbolic link; refusing to write through it")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    folder_link = tmp_path / "folder_link"
    folder_link.symlink_to(out)
    for bad in (a_file, folder_link):
        assert _refusal(checked_output_folder, bad, [], overwrite=True) == (
            f"{bad} must be a folder (not a file or a symbolic link)")
