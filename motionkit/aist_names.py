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
    "music_tempo",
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


def music_id_of(name: str) -> str | None:
    """The AIST music id of a music id, a sequence name or a file name, or ``None``.

    Accepts ``mBR0``, ``gBR_sBM_cAll_d04_mBR0_ch01`` and
    ``path/gBR_sBM_cAll_d04_mBR0_ch01.npy`` (the part before the first dot of the
    last path component), and mirrored copies ``MgBR_sBM_cAll_d04_mBR0_ch01``
    (``--mirror``).  Any other name -- e.g. a FACT-protocol prediction
    ``take_01_dancer_02_main_v2`` -- has no music id.
    """
    stem = str(name).replace("\\", "/").rsplit("/", 1)[-1].split(".", 1)[0]
    if music_tempo(stem) is not None:
        return stem
    parsed = parse_sequence_name(stem)
    if parsed is None and stem.startswith("M"):  # a mirrored copy M{name} (--mirror) keeps its music
        parsed = parse_sequence_name(stem[1:])
    if parsed is not None and music_tempo(parsed.music_id) is not None:
        return parsed.music_id
    return None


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
