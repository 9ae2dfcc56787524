"""HumanML3D caption lines and the TextGrid reader."""

import pytest

from motionkit.convert.textgrid import TextGridError, parse_textgrid, read_textgrid, transcript
from motionkit.convert.texts import aist_captions, caption_line, speech_captions
from motionkit.data import Caption, parse_caption_line

SHORT = '''File type = "ooTextFile"
Object class = "TextGrid"

0
2.5
<exists>
2
"IntervalTier"
"words"
0
2.5
3
0
1.0
"say ""hi"""
1.0
1.5
""
1.5
2.5
"there"
"TextTier"
"marks"
0
2.5
1
1.25
"beep"
'''

LONG = '''File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 2.5
tiers? <exists>
size = 1
item []:
    item [1]:
        class = "IntervalTier"
        name = "Words"
        xmin = 0
        xmax = 2.5
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 1.0
            text = "say ""hi"""
        intervals [2]:
            xmin = 1.0
            xmax = 1.5
            text = "sp"
        intervals [3]:
            xmin = 1.5
            xmax = 2.5
            text = "there [2]"
'''


def test_short_and_long_formats_parse_to_the_same_words():
    short = parse_textgrid(SHORT)
    assert [t.name for t in short] == ["words", "marks"]
    assert short[0].intervals[0].text == 'say "hi"' and short[0].intervals[2].xmin == 1.5
    assert short[1].kind == "TextTier" and short[1].intervals[0].xmin == 1.25
    long = parse_textgrid(LONG)
    assert long[0].intervals[2].text == "there [2]"  # brackets inside strings are text
    assert transcript(short) == 'say "hi" there'
    assert transcript(long) == 'say "hi" there [2]'
    assert transcript(short, start=1.2) == "there"


def test_utf16_files_and_errors(tmp_path):
    path = tmp_path / "a.TextGrid"
    path.write_bytes(SHORT.replace("there", "café").encode("utf-16"))
    assert transcript(read_textgrid(path)) == 'say "hi" café'
    with pytest.raises(TextGridError, match="not a TextGrid"):
        parse_textgrid("hello")
    with pytest.raises(TextGridError, match="truncated or malformed TextGrid"):
        parse_textgrid(SHORT[: len(SHORT) // 2])


def test_caption_lines_have_the_humanml3d_shape():
    line = caption_line("a man walks.", [("a", None), ("man", "NOUN"), ("walks", "VERB")])
    assert line == "a man walks.#a/DET man/NOUN walks/VERB#0.0#0.0"
    parsed = parse_caption_line(line)
    assert parsed == Caption(text="a man walks.", tokens=("a/DET", "man/NOUN", "walks/VERB"))
    for line in aist_captions(genre="gLH", situation="sFM", bpm=125) + speech_captions("Well, it's hip-hop!"):
        caption, tokens, start, end = line.split("#")
        assert caption and start == "0.0" and end == "0.0"
        assert all(token.count("/") == 1 and token.split("/")[0].isalnum() for token in tokens.split(" "))
    assert aist_captions(genre="gLH", situation="sFM", bpm=125)[0].startswith(
        "a dancer performs an advanced LA style hip-hop dance to music at 125 bpm.")
    assert "fast" in aist_captions(genre="gBR", situation="sBM", bpm=130)[1]
    assert "slow" in aist_captions(genre="gBR", situation="sBM", bpm=80)[1]
    assert speech_captions("")[0].startswith("a person gestures while talking.")


@pytest.mark.filterwarnings("ignore")  # librosa warns before falling back to audioread
def test_unreadable_audio_is_a_parameter_error(tmp_path):
    from motionkit import ParameterError
    from motionkit.audio import audio_features

    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"")
    with pytest.raises(ParameterError, match="cannot read audio"):
        audio_features(broken)
