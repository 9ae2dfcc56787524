"""Pins of the training slices (issue 20's ``motionkit.convert.slicing``; issue 25).

Expected ranges are worked out by hand from the rules the module reproduces, at the source's
frame rate where that is where the rule lives: MCM's ``aist/crop_into_pieces.py`` keeps a window
of 600 source frames (60 FPS) starting every 60 frames while ``start + 600 <= len``; the default
adds one window ending at the last frame; the model repositories' loaders keep 64 to 199 rows.
"""

from __future__ import annotations

import pytest

from motionkit import ParameterError
from motionkit.convert.slicing import SLICE_PRESETS, SliceSpec, slice_ranges, slice_spec

DEFAULT, MCM = SLICE_PRESETS["default"], SLICE_PRESETS["mcm"]


def test_mcm_keeps_only_windows_inside_the_source():
    # 719 frames at 60 FPS: starts 0 and 60 fit (660 <= 719), 120 does not (720 > 719); at 20 FPS the
    # joints have 240 frames, so only the source length can refuse the third window.
    assert slice_ranges(240, 719 / 60, MCM) == [(0, 200), (20, 220)]
    # 720 source frames: the third window fits exactly.
    assert slice_ranges(240, 720 / 60, MCM) == [(0, 200), (20, 220), (40, 240)]


def test_the_default_tail_window_is_added_once():
    # 15 s: the regular windows (0-200, 100-300) already end at the last frame; no duplicate.
    assert slice_ranges(300, 15.0, DEFAULT) == [(0, 200), (100, 300)]
    # 14 s: they end at 200 of 280: one window ending at frame 280 is added.
    assert slice_ranges(280, 14.0, DEFAULT) == [(0, 200), (80, 280)]


def test_short_sequences_are_one_slice_if_a_vq_window_fits():
    assert slice_ranges(65, 65 / 20, DEFAULT) == [(0, 65)]  # 64 feature rows: kept
    assert slice_ranges(64, 64 / 20, DEFAULT) == []  # 63 rows: no loader keeps it
    assert slice_ranges(199, 199 / 20, MCM) == [(0, 199)]  # MCM's _slice0 of a short dance


def test_no_slice_runs_past_the_last_joint_frame():
    # A source said to be longer than its joints (audio longer than motion, say): the joints bound.
    assert slice_ranges(240, 20.0, DEFAULT) == [(0, 200), (40, 240)]
    assert slice_ranges(219, 12.0, MCM) == [(0, 200)]


def test_presets_and_custom_specs():
    assert slice_spec() == SliceSpec(10.0, 5.0, "end", "default")
    assert slice_spec("none") is None
    assert slice_spec("mcm", window_s=8) == SliceSpec(8.0, 1.0, "drop", "mcm (custom)")
    assert slice_spec("default", stride_s=2) == SliceSpec(10.0, 2.0, "end", "default (custom)")
    with pytest.raises(ParameterError) as error:
        slice_spec("none", stride_s=2)
    assert str(error.value) == "--slice-window / --slice-stride need slices (not --slices none)"
    with pytest.raises(ParameterError) as error:
        slice_spec("bogus")
    assert str(error.value) == "slices must be one of default, mcm, none, got 'bogus'"


@pytest.mark.parametrize("window_s", [3.25, 10.0])
def test_windows_of_64_to_199_rows_are_accepted(window_s):
    assert SliceSpec(window_s=window_s).window_s == window_s


@pytest.mark.parametrize("window_s", [3.2, 10.05, float("nan")])
def test_windows_outside_what_the_loaders_keep_are_refused(window_s):
    with pytest.raises(ParameterError) as error:
        SliceSpec(window_s=window_s)
    assert str(error.value) == ("the slice window must be 3.25 to 10 s (64-199 feature rows at 20 FPS, what every "
                                f"loader keeps), got {window_s!r}")


def test_strides_of_at_least_one_frame_and_the_two_tails():
    assert SliceSpec(stride_s=0.05).stride_s == 0.05  # one 20-FPS frame
    with pytest.raises(ParameterError) as error:
        SliceSpec(stride_s=0.02)
    assert str(error.value) == "the slice stride must be at least 0.05 s, got 0.02"
    assert SliceSpec(tail="drop").tail == "drop" and SliceSpec(tail="end").tail == "end"
    with pytest.raises(ParameterError) as error:
        SliceSpec(tail="END")
    assert str(error.value) == "slice tail must be 'end' or 'drop', got 'END'"


def test_manifest_records_frames_rows_and_names():
    assert DEFAULT.manifest() == {"window_s": 10.0, "stride_s": 5.0, "tail": "end", "name": "default",
                                  "frames": 200, "min_rows": 64, "names": "{id}_slice{k}"}
    assert SliceSpec(window_s=9.5, name="x").manifest()["frames"] == 190
