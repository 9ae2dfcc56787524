"""Token arrays for the T2M text encoder (numpy only, no torch).

The evaluator's text encoder reads, per caption, 22 tokens (``sos``, up to 20
``word/POS`` tokens, ``eos``, then ``unk`` padding), each turned into a 300-d
GloVe vector and a 15-d POS one-hot.  HumanML3D's ``texts/*.txt`` already hold
the ``word/POS`` tokens (spaCy ``en_core_web_sm`` tags, NOUN/VERB lemmatised).

The GloVe subset of the reference (``glove/our_vab_data.npy``,
``our_vab_words.pkl``, ``our_vab_idx.pkl``) is not shipped with motionkit; load
it with :func:`load_word_vectors` or pass any mapping from word to vector that
contains ``sos``, ``eos`` and ``unk``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from ..exceptions import ParameterError

__all__ = [
    "POS_CATEGORIES",
    "VIP_WORDS",
    "MAX_TEXT_LEN",
    "encode_tokens",
    "encode_captions",
    "load_word_vectors",
]

#: POS classes of the one-hot, in channel order.
POS_CATEGORIES = (
    "VERB", "NOUN", "DET", "ADP", "NUM", "AUX", "PRON", "ADJ", "ADV",
    "Loc_VIP", "Body_VIP", "Obj_VIP", "Act_VIP", "Desc_VIP", "OTHER",
)  # fmt: skip
_POS_INDEX = {name: index for index, name in enumerate(POS_CATEGORIES)}

#: Words whose POS is replaced by a "very important" class (first match wins,
#: in this order), as the evaluator was trained.
VIP_WORDS = {
    "Loc_VIP": ("left", "right", "clockwise", "counterclockwise", "anticlockwise", "forward", "back",
                "backward", "up", "down", "straight", "curve"),
    "Body_VIP": ("arm", "chin", "foot", "feet", "face", "hand", "mouth", "leg", "waist", "eye", "knee",
                 "shoulder", "thigh"),
    "Obj_VIP": ("stair", "dumbbell", "chair", "window", "floor", "car", "ball", "handrail", "baseball",
                "basketball"),
    "Act_VIP": ("walk", "run", "swing", "pick", "bring", "kick", "put", "squat", "throw", "hop", "dance",
                "jump", "turn", "stumble", "stop", "sit", "lift", "lower", "raise", "wash", "stand",
                "kneel", "stroll", "rub", "bend", "balance", "flap", "jog", "shuffle", "lean", "rotate",
                "spin", "spread", "climb"),
    "Desc_VIP": ("slowly", "carefully", "fast", "careful", "slow", "quickly", "happy", "angry", "sad",
                 "happily", "angrily", "sadly"),
}  # fmt: skip
_VIP_OF_WORD = {}
for _category, _words in VIP_WORDS.items():
    for _word in _words:
        _VIP_OF_WORD.setdefault(_word, _category)

#: Caption tokens kept (sos and eos come on top: 22 tokens in all).
MAX_TEXT_LEN = 20


def _pos_one_hot(category: str) -> np.ndarray:
    vector = np.zeros(len(POS_CATEGORIES), dtype=np.float32)
    vector[_POS_INDEX.get(category, _POS_INDEX["OTHER"])] = 1.0
    return vector


def _lookup(token: str, word_vectors: Mapping):
    word, sep, pos = token.partition("/")
    if not sep:
        raise ParameterError(f"tokens must be 'word/POS' strings, got {token!r}")
    if word in word_vectors:
        return word_vectors[word], _pos_one_hot(_VIP_OF_WORD.get(word, pos))
    # Out-of-vocabulary words become 'unk' with POS OTHER.
    return word_vectors["unk"], _pos_one_hot("OTHER")


def encode_tokens(tokens: Sequence[str], word_vectors: Mapping, *, max_text_len: int = MAX_TEXT_LEN):
    """Arrays of one caption for :meth:`motionkit.t2m.T2MEvaluator.embed_texts`.

    Parameters
    ----------
    tokens : sequence of str
        ``word/POS`` tokens of the caption (HumanML3D ``texts/*.txt`` format).
    word_vectors : Mapping[str, array_like (300,)]
        GloVe vectors; must contain ``sos``, ``eos`` and ``unk``.
    max_text_len : int, keyword-only
        Tokens kept before sos/eos are added (20 in the protocol).

    Returns
    -------
    word_embeddings : np.ndarray, shape (max_text_len + 2, 300), float32
    pos_one_hots : np.ndarray, shape (max_text_len + 2, 15), float32
    length : int
        Tokens including sos and eos (the reference's ``cap_len``); positions
        beyond it hold ``unk/OTHER`` padding.
    """
    missing = [word for word in ("sos", "eos", "unk") if word not in word_vectors]
    if missing:
        raise ParameterError(f"word_vectors must contain the special words sos, eos and unk; missing {missing}")
    tokens = [str(token) for token in tokens]
    body = tokens[:max_text_len]
    padded = ["sos/OTHER"] + body + ["eos/OTHER"]
    length = len(padded)
    padded += ["unk/OTHER"] * (max_text_len + 2 - length)
    vectors, one_hots = zip(*(_lookup(token, word_vectors) for token in padded))
    return np.asarray(vectors, dtype=np.float32), np.stack(one_hots), length


def encode_captions(token_lists: Sequence[Sequence[str]], word_vectors: Mapping, *, max_text_len: int = MAX_TEXT_LEN):
    """:func:`encode_tokens` over several captions, stacked.

    Returns
    -------
    word_embeddings : np.ndarray, shape (N, max_text_len + 2, 300)
    pos_one_hots : np.ndarray, shape (N, max_text_len + 2, 15)
    lengths : np.ndarray, shape (N,), int64
    """
    if len(token_lists) == 0:
        raise ParameterError("token_lists holds no caption")
    encoded = [encode_tokens(tokens, word_vectors, max_text_len=max_text_len) for tokens in token_lists]
    words, pos, lengths = zip(*encoded)
    return np.stack(words), np.stack(pos), np.asarray(lengths, dtype=np.int64)


def _checked_vocabulary(words, word_to_index, num_vectors: int, names: tuple) -> None:
    """The reference's files hold a list of str and a dict str -> row; anything else is refused."""
    if not isinstance(words, list) or not all(isinstance(word, str) for word in words):
        raise ParameterError(f"{names[0]}: expected a list of words (str), got {type(words).__name__}")
    if not isinstance(word_to_index, dict):
        raise ParameterError(f"{names[1]}: expected a dict word -> row, got {type(word_to_index).__name__}")
    for word, index in word_to_index.items():
        integer = isinstance(index, (int, np.integer)) and not isinstance(index, (bool, np.bool_))
        if not isinstance(word, str) or not integer or not 0 <= int(index) < num_vectors:
            raise ParameterError(
                f"{names[1]}: entry {word!r}: {index!r} is not a row of the {num_vectors} vectors "
                "(expected a dict str -> int)"
            )
    missing = [word for word in words if word not in word_to_index]
    if missing:
        raise ParameterError(f"{names[1]} has no row for {len(missing)} words of {names[0]} (first {missing[0]!r})")


def _read_glove_file(path: str, read):
    from ..io import InputFileError

    try:
        return read(path)
    except InputFileError:
        raise
    except Exception as error:  # missing file, not a pickle / .npy, refused global: one line
        raise ParameterError(f"could not read the GloVe file {path}: {error}") from None


def load_word_vectors(folder, *, prefix: str = "our_vab") -> dict:
    """Read the reference's GloVe subset (``<prefix>_data.npy``, ``_words.pkl``, ``_idx.pkl``).

    The two ``.pkl`` files are read with motionkit's restricted unpickler
    (:func:`motionkit.body.safe_load_pickle`: no code runs, whatever the
    file holds) and must be what the official download holds: a list of
    ``str`` and a dict ``str -> int`` (a row of the ``(N, 300)`` vectors).

    Returns
    -------
    dict[str, np.ndarray]
        Word -> 300-d vector.

    Raises
    ------
    motionkit.ParameterError
        A file is missing, not a regular file, over the size limits, not a
        plain pickle / numeric ``.npy``, or holds anything else (the message
        names the file).
    """
    from ..body.safe_pickle import safe_load_pickle
    from ..io import load_npy

    folder = os.fspath(folder)
    paths = [os.path.join(folder, f"{prefix}_{suffix}") for suffix in ("data.npy", "words.pkl", "idx.pkl")]
    vectors = _read_glove_file(paths[0], load_npy)
    if vectors.ndim != 2 or not np.all(np.isfinite(vectors)):
        raise ParameterError(f"{paths[0]}: expected finite word vectors (N, 300), got shape {vectors.shape}")
    words = _read_glove_file(paths[1], safe_load_pickle)
    word_to_index = _read_glove_file(paths[2], safe_load_pickle)
    _checked_vocabulary(words, word_to_index, len(vectors), (paths[1], paths[2]))
    return {word: vectors[int(word_to_index[word])] for word in words}
