"""Captions in the HumanML3D text format: ``caption#tok/POS tok/POS ...#start#end``.

HumanML3D tokens are spaCy lemmas with coarse POS tags (``a/DET man/NOUN
kick/VERB ...``); ``start``/``end`` are ``0.0`` for a caption of the whole clip.
Our captions are built from templates whose words we tag ourselves, so no
tagger is needed; transcript words (BEAT2) are tagged ``OTHER`` -- the class
the T2M evaluator gives any word it does not know.
"""

from __future__ import annotations

import re

__all__ = [
    "AIST_GENRES",
    "AIST_SITUATIONS",
    "caption_line",
    "aist_captions",
    "speech_captions",
]

from ..aist_names import AIST_GENRES, AIST_SITUATIONS  # noqa: E402  (re-exported)

#: POS of the words our templates use.
_POS = {
    "a": "DET", "an": "DET", "the": "DET", "to": "ADP", "at": "ADP", "per": "ADP", "in": "ADP", "with": "ADP",
    "following": "VERB", "beat": "NOUN", "beats": "NOUN", "minute": "NOUN", "music": "NOUN",
    "song": "NOUN", "dance": "NOUN", "routine": "NOUN", "style": "NOUN", "dancer": "NOUN",
    "person": "NOUN", "someone": "PRON", "perform": "VERB", "performs": "VERB", "dance_v": "VERB",
    "dances": "VERB", "does": "VERB", "do": "VERB", "say": "VERB", "says": "VERB", "speaker": "NOUN",
    "basic": "ADJ", "advanced": "ADJ", "slow": "ADJ", "moderate": "ADJ", "fast": "ADJ",
    "moving": "VERB", "camera": "NOUN", "group": "NOUN", "showcase": "NOUN", "cypher": "NOUN",
    "battle": "NOUN", "bpm": "NOUN", "while": "SCONJ", "talking": "VERB", "gestures": "VERB",
    "gesture": "VERB",
}
_LEMMA = {"performs": "perform", "dances": "dance", "does": "do", "says": "say", "beats": "beat",
          "gestures": "gesture"}


def _token(word: str, pos: str | None = None) -> str:
    lowered = word.lower()
    if pos is None:
        pos = _POS.get(lowered, "NOUN")
    if pos in ("NOUN", "VERB"):
        lowered = _LEMMA.get(lowered, lowered)
    return f"{lowered}/{pos}"


def _words(text: str) -> list:
    # As the T2M text builder does: drop '-', keep alphabetic tokens.
    return [w for w in re.findall(r"[A-Za-z0-9']+", text.replace("-", "")) if w.isalpha() or w.isdigit()]


def caption_line(caption: str, tagged_words, *, start: float = 0.0, end: float = 0.0) -> str:
    """One line of a HumanML3D text file.

    Parameters
    ----------
    caption : str
        The sentence as shown to people.
    tagged_words : iterable of (str, str or None)
        Its words with their POS tags (``None``: look the word up).
    start, end : float
        Span of the caption in seconds (``0.0, 0.0`` = the whole clip).
    """
    tokens = " ".join(_token(word, pos) for word, pos in tagged_words)
    caption = caption.replace("#", " ").replace("\n", " ").strip()
    return f"{caption}#{tokens}#{start:.1f}#{end:.1f}"


def _article(next_word: str) -> str:
    return "an" if next_word[:1].lower() in "aeiou" else "a"


def _tempo_word(bpm: float) -> str:
    if bpm < 100:
        return "slow"
    if bpm < 120:
        return "moderate"
    return "fast"


def aist_captions(*, genre: str, situation: str, bpm: float | None) -> list:
    """Three HumanML3D caption lines describing an AIST++ dance.

    Parameters
    ----------
    genre : str
        AIST genre code (``gBR``...) or a genre name.
    situation : str
        AIST situation code (``sBM``/``sFM``...) or a description.
    bpm : float or None
        Tempo of the music.

    Returns
    -------
    list of str

    Examples
    --------
    >>> aist_captions(genre="gBR", situation="sBM", bpm=80)[0]
    'a dancer performs a basic break dance to music at 80 bpm.#a/DET dancer/NOUN perform/VERB a/DET basic/ADJ break/NOUN dance/NOUN to/ADP music/NOUN at/ADP 80/NUM bpm/NOUN#0.0#0.0'
    """
    genre_name = AIST_GENRES.get(genre, genre)
    situation_name = AIST_SITUATIONS.get(situation, situation)
    genre_words = [(w, "PROPN" if w.isupper() else "NOUN") for w in _words(genre_name)]
    situation_words = [(w, "ADJ" if w in ("basic", "advanced") else None) for w in _words(situation_name)]
    article = _article(situation_name)
    lines = []
    if bpm is not None:
        bpm_text = f"{bpm:g}"
        lines.append(
            caption_line(
                f"a dancer performs {article} {situation_name} {genre_name} dance to music at {bpm_text} bpm.",
                [("a", None), ("dancer", None), ("performs", None), (article, None), *situation_words, *genre_words,
                 ("dance", "NOUN"), ("to", None), ("music", None), ("at", None), (bpm_text, "NUM"), ("bpm", None)],
            )
        )
        tempo = _tempo_word(bpm)
        lines.append(
            caption_line(
                f"someone dances {genre_name} to a {tempo} song.",
                [("someone", None), ("dances", "VERB"), *genre_words, ("to", None), ("a", None), (tempo, None),
                 ("song", None)],
            )
        )
    else:
        lines.append(
            caption_line(
                f"a dancer performs {article} {situation_name} {genre_name} dance to music.",
                [("a", None), ("dancer", None), ("performs", None), (article, None), *situation_words, *genre_words,
                 ("dance", "NOUN"), ("to", None), ("music", None)],
            )
        )
    lines.append(
        caption_line(
            f"a person does {article} {situation_name} {genre_name} routine following the beat.",
            [("a", None), ("person", None), ("does", None), (article, None), *situation_words, *genre_words,
             ("routine", None), ("following", None), ("the", None), ("beat", None)],
        )
    )
    return lines


def speech_captions(words: str) -> list:
    """One HumanML3D caption line for a co-speech clip: the spoken transcript.

    The caption is ``a person says "<transcript>"``; transcript words are
    tagged ``OTHER``.  An empty transcript gives ``a person gestures while
    talking.``
    """
    spoken = _words(words)
    if not spoken:
        return [
            caption_line(
                "a person gestures while talking.",
                [("a", None), ("person", None), ("gestures", "VERB"), ("while", None), ("talking", None)],
            )
        ]
    sentence = " ".join(words.split())
    return [
        caption_line(
            f'a person says "{sentence}"',
            [("a", None), ("person", None), ("says", None), *((w, "OTHER") for w in spoken)],
        )
    ]
