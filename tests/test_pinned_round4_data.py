"""Pinned behaviour of motionkit.data (issue 25): HumanML3D caption lines and spans.

Expected values are worked out by hand from the HumanML3D file format (``caption#tok/POS
...#start#end``, spans in seconds, ``0#0`` = whole clip) and text-to-motion's frame rule
``motion[int(start * fps):int(end * fps)]``.
"""

from __future__ import annotations

import pytest

from motionkit import ParameterError
from motionkit.data import Caption, parse_caption_line, read_captions


@pytest.mark.parametrize(("caption", "frames", "fps", "span"), [
    (Caption("a"), 50, 20.0, (0, 50)),
    (Caption("a", start_s=1.25, end_s=3.5), 100, 20.0, (25, 70)),
    (Caption("a", start_s=1.0, end_s=2.0), 100, 30.0, (30, 60)),
    (Caption("a", start_s=0.07, end_s=0.99), 100, 20.0, (1, 19)),     # int() truncates: 1.4 -> 1, 19.8 -> 19
    (Caption("a", start_s=-1.0, end_s=0.5), 100, 20.0, (0, 10)),      # clipped to the clip
    (Caption("a", start_s=2.0, end_s=9.0), 100, 20.0, (40, 100)),
    (Caption("a", start_s=7.0, end_s=9.0), 100, 20.0, (100, 100)),
    (Caption("a", start_s=3.0, end_s=1.0), 100, 20.0, (60, 60)),      # never ends before it begins
    (Caption("a", start_s=0.0, end_s=1.0), 100, 20.0, (0, 20)),       # start 0 alone is not the whole clip
    (Caption("a", start_s=1.0, end_s=0.0), 100, 20.0, (20, 20)),
])
def test_frame_span(caption, frames, fps, span):
    assert caption.frame_span(frames, fps=fps) == span


def test_frame_span_default_rate_is_20_fps_and_whole_clip_needs_both_zero():
    assert Caption("a", start_s=1.0, end_s=2.0).frame_span(100) == (20, 40)
    assert Caption("a").whole_clip and not Caption("a", end_s=1.0).whole_clip
    assert not Caption("a", start_s=1.0).whole_clip
    assert Caption("a").frame_span(7.0) == (0, 7) and type(Caption("a").frame_span(7.0)[1]) is int


@pytest.mark.parametrize(("line", "expected"), [
    ("  a man walks  \n", Caption("a man walks")),
    ("a man walks#a/DET man/NOUN walk/VERB#0.0#0.0\n", Caption("a man walks", ("a/DET", "man/NOUN", "walk/VERB"))),
    (" he jumps #he/PRON  jump/VERB #1.5#2.25", Caption("he jumps", ("he/PRON", "jump/VERB"), 1.5, 2.25)),
    ("x#x/X# #", Caption("x", ("x/X",), 0.0, 0.0)),                 # empty span fields are 0
    ("x#x/X#nan#nan", Caption("x", ("x/X",), 0.0, 0.0)),            # HumanML3D's NaN spans: whole clip
    ("x#x/X#1.0#nan", Caption("x", ("x/X",), 0.0, 0.0)),
    ("x#x/X#nan#2.0", Caption("x", ("x/X",), 0.0, 0.0)),
    ("x##3#3", Caption("x", (), 3.0, 3.0)),
])
def test_parse_caption_line(line, expected):
    assert parse_caption_line(line) == expected


@pytest.mark.parametrize(("line", "message"), [
    ("a#b", "here: expected 'caption#tok/POS ...#start#end' (4 '#'-separated fields), got 2 fields in 'a#b'"),
    (" a#b#1 \n", "here: expected 'caption#tok/POS ...#start#end' (4 '#'-separated fields), got 3 fields in 'a#b#1'"),
    ("a#b#1#2#3", "here: expected 'caption#tok/POS ...#start#end' (4 '#'-separated fields), got 5 fields in "
                  "'a#b#1#2#3'"),
    ("a#b#one#2", "here: the span fields must be seconds, got 'one' and '2'"),
    ("a#b#1#two", "here: the span fields must be seconds, got '1' and 'two'"),
    ("a#b#2.5#1.0", "here: span end 1.0 s is before its start 2.5 s"),
])
def test_malformed_caption_lines_are_named(line, message):
    with pytest.raises(ParameterError) as error:
        parse_caption_line(line, source="here")
    assert str(error.value) == message


def test_default_source_of_a_message():
    with pytest.raises(ParameterError, match="^caption line: expected"):
        parse_caption_line("a#b")


def test_read_captions_skips_blank_lines_and_names_the_bad_line(tmp_path):
    path = tmp_path / "000001.txt"
    path.write_text("first#f/X#0#0\n\n   \nsecond — café#s/X#1#2\n", encoding="utf-8")
    assert read_captions(path) == [Caption("first", ("f/X",)), Caption("second — café", ("s/X",), 1.0, 2.0)]
    path.write_text("ok#o/X#0#0\n\nbad#b/X#3#1\n", encoding="utf-8")
    with pytest.raises(ParameterError) as error:
        read_captions(str(path))
    assert str(error.value) == f"{path}:3: span end 1.0 s is before its start 3.0 s"
    path.write_text("")
    assert read_captions(path) == []
