"""AIST++ naming: sequence names, music ids, genres, situations and the tempo of each music piece.

The one owner of these rules (data_formats.md §1.6): the converter, the
music beats of the dance metrics and the evaluation all import them from here.

A sequence name is ``gBR_sBM_cAll_d04_mBR0_ch01``: genre ``gBR`` / situation
``sBM`` / camera ``cAll`` / dancer ``d04`` / music ``mBR0`` / choreography
``ch01``.  A music id is ``m`` + a genre code + one digit ``0..5`` (60 pieces);
its tempo is ``80 + 10 n`` BPM, House (``mHO``) ``110 + 5 n`` (google-research/mint
``tools/preprocessing.py::_get_tempo``; the same values as the independent
table of sagar0dutta/aist_tempo_est ``music_id_tempo.json``).

Only ASCII letters and digits match (``\\d`` would accept ``'٠'``), and a
pattern must match the whole name (a trailing newline is not a name).

>>> parse_sequence_name("gBR_sBM_cAll_d04_mBR0_ch01").music_id
'mBR0'
>>> music_tempo("mHO5"), music_tempo("mBR9")
(135.0, None)
>>> music_id_of("take_01_dancer_02_main_v2") is None
True
>>> music_id_of("test_gPO_sBM_cAll_d10_mPO1_ch02_000"), crossmodal_split("gPO_sBM_cAll_d10_mPO1_ch02")
('mPO1', 'test')
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass

from .exceptions import ParameterError

__all__ = [
    "AIST_GENRES",
    "AIST_SITUATIONS",
    "AIST_FPS",
    "AistName",
    "parse_sequence_name",
    "music_id_of",
    "sequence_name_in",
    "music_tempo",
    "CROSSMODAL_TESTVAL_MUSIC",
    "crossmodal_split",
    "aist_music_tempo",
]

#: Frame rate of every AIST++ annotation (data_formats.md §1.3).
AIST_FPS = 60.0

#: AIST++ genre codes (google/aistplusplus_dataset ``visualizer/categ2name.json``).
AIST_GENRES = {
    "gBR": "break",
    "gPO": "pop",
    "gLO": "lock",
    "gMH": "middle hip-hop",
    "gLH": "LA style hip-hop",
    "gHO": "house",
    "gWA": "waack",
    "gKR": "krump",
    "gJS": "street jazz",
    "gJB": "ballet jazz",
}

#: AIST situation codes; AIST++ only has sBM and sFM.
AIST_SITUATIONS = {
    "sBM": "basic",
    "sFM": "advanced",
    "sMM": "moving camera",
    "sGR": "group",
    "sSH": "showcase",
    "sCY": "cypher",
    "sBT": "battle",
}

_SEQUENCE = re.compile(
    r"(g[A-Z]{2})_(s[A-Z]{2})_(c[A-Za-z0-9]+)_(d[0-9]+)_(m[A-Z]{2}[0-9])_(ch[0-9]+)", flags=re.ASCII
)
_MUSIC = re.compile(r"m([A-Z]{2})([0-9])", flags=re.ASCII)
# A sequence name inside a longer file stem: whole ``_``/``-`` separated tokens only
# (``test_{name}``, ``{name}_000``, ``{name}_{music}``, ``M{name}``), never part of a token.
_EMBEDDED = re.compile(r"(?:\A|(?<=[_-]))M?(" + _SEQUENCE.pattern + r")(?=\Z|[_-])", flags=re.ASCII)
_TOKEN_SEPARATORS = re.compile(r"[_-]")

#: The ten music pieces of the crossmodal val and test splits, one per genre
#: (google/aistplusplus_api ``aist_plusplus/split_setting.py``, ``MUSIC_ID_TESTVAL``).
CROSSMODAL_TESTVAL_MUSIC = frozenset({"mBR0", "mPO1", "mLO2", "mMH3", "mLH4", "mHO5", "mWA0", "mKR2", "mJS3", "mJB5"})


@dataclass(frozen=True)
class AistName:
    """The fields of an AIST++ sequence name."""

    genre: str
    situation: str
    camera: str
    dancer: str
    music_id: str
    choreography: str

    def as_dict(self) -> dict:
        return asdict(self)


def parse_sequence_name(name: str) -> AistName | None:
    """Fields of an AIST++ sequence name such as ``gBR_sBM_cAll_d04_mBR0_ch01``.

    Returns
    -------
    AistName or None
        ``None`` when the whole of ``name`` does not follow the AIST convention.
    """
    match = _SEQUENCE.fullmatch(name) if isinstance(name, str) else None
    return AistName(*match.groups()) if match else None


def music_tempo(music_id: str) -> float | None:
    """Tempo (BPM) of one of the 60 AIST music pieces; ``None`` for any other id.

    ``mBR0`` -> 80, ..., ``mBR5`` -> 130; ``mHO0`` -> 110, ..., ``mHO5`` -> 135.
    Digits 6..9 and unknown genres are not AIST pieces (mint's ``_get_tempo``
    would extrapolate ``mBR9`` to 170 BPM; no such piece exists).
    """
    match = _MUSIC.fullmatch(music_id) if isinstance(music_id, str) else None
    if not match or "g" + match.group(1) not in AIST_GENRES:
        return None
    digit = int(match.group(2))
    if digit > 5:
        return None
    return float(110 + 5 * digit) if match.group(1) == "HO" else float(80 + 10 * digit)


def _stem(name) -> str:
    return str(name).replace("\\", "/").rsplit("/", 1)[-1].split(".", 1)[0]


def sequence_name_in(name: str) -> str | None:
    """The AIST++ sequence name inside a file name, or ``None``.

    The name must appear as whole ``_`` / ``-`` separated tokens of the stem
    (the part before the first dot of the last path component): EDGE's
    ``test_{name}`` and ``{epoch}_{k}_{name}_slice{i}``, FACT's
    ``{name}_{music}``, Bailando's ``{name}.pkl.npy``, ``mcm sample``'s
    ``{name}_{k:03d}``, a mirrored ``M{name}``.  ``xgBR_...`` (glued to another
    word) or ``..._ch01x`` are not names.

    >>> sequence_name_in("10_3_MgBR_sBM_cAll_d04_mBR0_ch02_slice3.npy")
    'gBR_sBM_cAll_d04_mBR0_ch02'
    """
    match = _EMBEDDED.search(_stem(name))
    return match.group(1) if match else None


def music_id_of(name: str) -> str | None:
    """The AIST music id of a music id, a sequence name or a file name, or ``None``.

    One rule for every naming style (:func:`sequence_name_in`):

    1. the stem is a music id (``mBR0.wav``);
    2. the stem holds a sequence name: a music-id token right after it is the
       music the motion was generated for (FACT's ``{name}_{music}``), else the
       sequence's own music (``gBR_sBM_cAll_d04_mBR0_ch01_000`` -> ``mBR0``);
    3. else a music id followed by a suffix (``mBR0_000``: the first token).

    Any other name -- e.g. a FACT-protocol prediction ``take_01_dancer_02_main_v2``,
    or ``gBR_sBM_cAll_d04_mBR9_ch01`` (no piece ``mBR9``) -- has no music id.
    """
    stem = _stem(name)
    if music_tempo(stem) is not None:
        return stem
    match = _EMBEDDED.search(stem)
    if match is not None:
        following = _TOKEN_SEPARATORS.split(stem[match.end():].lstrip("_-"), maxsplit=1)[0]
        if music_tempo(following) is not None:
            return following
        music_id = parse_sequence_name(match.group(1)).music_id
        return music_id if music_tempo(music_id) is not None else None
    first = _TOKEN_SEPARATORS.split(stem, maxsplit=1)[0]
    return first if music_tempo(first) is not None else None


def crossmodal_split(name: str) -> str | None:
    """The crossmodal split of an AIST++ sequence name: ``"train"``, ``"val"``, ``"test"`` or ``None``.

    The rule of google/aistplusplus_api ``aist_plusplus/split_setting.py``
    (``get_split(task="generation")``) that the released
    ``splits/crossmodal_*.txt`` lists follow:

    - val / test: basic dances (``sBM``) of the ten :data:`CROSSMODAL_TESTVAL_MUSIC`
      pieces, choreography ``ch01`` (val) or ``ch02`` (test);
    - train: every other piece's sequences except the basic ``ch01`` / ``ch02``
      choreographies of any genre (held out so that val/test choreographies are unseen);
    - ``None``: the rest (other sequences of the ten pieces, basic ``ch01`` / ``ch02`` of
      the other pieces) is in no crossmodal list.

    Checked against Stanford-TML/EDGE's copy of the released lists: the rule
    puts all 980 train names in train and all 20 test names in test.  The
    ignore list (45 badly reconstructed names) is not derivable and is applied
    separately.
    """
    fields = parse_sequence_name(name)
    if fields is None or music_tempo(fields.music_id) is None:
        return None
    held_out = fields.situation == "sBM" and fields.choreography in ("ch01", "ch02")
    if fields.music_id in CROSSMODAL_TESTVAL_MUSIC:
        return ("val" if fields.choreography == "ch01" else "test") if held_out else None
    return None if held_out else "train"


def aist_music_tempo(name: str) -> float:
    """Tempo prior (BPM) of the AIST music of ``name`` (a music id or sequence name).

    Raises
    ------
    motionkit.ParameterError
        ``name`` holds none of the 60 AIST music ids.
    """
    music_id = music_id_of(name)
    if music_id is None:
        raise ParameterError(
            f"cannot find an AIST++ music id (mBR0 .. mJB5, digits 0-5) in {name!r}; expected an id or a "
            "sequence name like gBR_sBM_cAll_d04_mBR0_ch01"
        )
    return music_tempo(music_id)
