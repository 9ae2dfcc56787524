"""The registry of dance metrics: one row per metric, from which everything else is derived.

:func:`motionkit.evaluation.evaluate_dance` scores the registered metrics; the
``motionkit eval --metric`` choices, the ``info`` text of a result and the
table in ``docs/dance_metrics.md`` (:func:`metric_table`, checked by a test)
all come from :data:`DANCE_METRICS`.  Adding a metric is one function plus one
row here.

Two families:

- ``"set"`` metrics score the whole set of predictions against the reference
  bank; ``score(features)`` receives ``{"kinetic": (gt, pred), "geometric":
  (gt, pred)}``, each z-scored with the bank's statistics;
- ``"sequence"`` metrics score each prediction; ``score(joints_60fps, beats,
  protocol)`` gets its 60-FPS joints, its music beats (``None`` unless the
  metric needs music) and the protocol name; the summary is the mean over the
  sequences whose score is defined.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal

from ..metrics.diversity import diversity
from ..metrics.fid import fid
from .dance_protocol import EDGE_FPS, clip_bas, clip_pfc

__all__ = ["DanceMetric", "DANCE_METRICS", "metric_table", "set_metrics", "sequence_metrics"]


@dataclass(frozen=True)
class DanceMetric:
    """One dance metric.

    Attributes
    ----------
    name : str
        Key in results and the ``--metric`` choice.
    family : {"set", "sequence"}
        Set metric (summary only) or per-sequence metric (mean in the summary).
    needs_bank : bool
        Needs the reference folder (``--gt``).
    needs_music : bool
        Needs the music folder (``--music``).
    description : str
        One line for the docs table.
    reference : str
        The code it reproduces.
    score : callable
        See the module docstring.
    info : callable, optional
        ``info(protocol) -> dict`` of settings added to a result's ``info``.
    """

    name: str
    family: Literal["set", "sequence"]
    needs_bank: bool
    needs_music: bool
    description: str
    reference: str
    score: Callable
    info: Callable | None = None

    @property
    def needs(self) -> str:
        """The inputs it needs, as CLI options (for messages and the docs table)."""
        return " + ".join([*(["--gt"] if self.needs_bank else []), *(["--music"] if self.needs_music else [])]) \
            or "--pred only"


def _bas_info(protocol: str) -> dict:
    return {"bas_variant": "fact (motion -> music)" if protocol == "fact" else "bailando (music -> motion)",
            "bas_sigma_frames": 3}


def _pfc_info(protocol: str) -> dict:
    return {"pfc_frame": f"{EDGE_FPS:g} FPS (stride 2 from 60), y-up"
            + (", 5-s windows" if protocol == "edge" else ", whole clips")}


_BAILANDO = "Bailando utils/metrics_new.py"
DANCE_METRICS = {metric.name: metric for metric in (
    DanceMetric("fid_k", "set", True, False, "FID of kinetic features (72-d for 24 joints)", _BAILANDO,
                lambda features: fid(features["kinetic"][1], features["kinetic"][0])),
    DanceMetric("fid_g", "set", True, False, "FID of geometric (Laban) features (32-d)", _BAILANDO,
                lambda features: fid(features["geometric"][1], features["geometric"][0])),
    DanceMetric("div_k", "set", True, False, "mean pairwise distance of kinetic features", _BAILANDO,
                lambda features: diversity(features["kinetic"][1])),
    DanceMetric("div_g", "set", True, False, "mean pairwise distance of geometric features", _BAILANDO,
                lambda features: diversity(features["geometric"][1])),
    DanceMetric("bas", "sequence", False, True, "beat alignment score, music and motion beats (sigma 3 frames)",
                "Bailando utils/beat_align_score.py; FACT with --protocol fact",
                lambda joints, beats, protocol: clip_bas(joints, beats, protocol), _bas_info),
    DanceMetric("pfc", "sequence", False, False, "physical foot contact (lower is better)", "EDGE eval/eval_pfc.py",
                lambda joints, beats, protocol: clip_pfc(joints, protocol), _pfc_info),
)}


def set_metrics(names) -> list:
    return [name for name in names if DANCE_METRICS[name].family == "set"]


def sequence_metrics(names) -> list:
    return [name for name in names if DANCE_METRICS[name].family == "sequence"]


def metric_table() -> str:
    """The markdown table of :data:`DANCE_METRICS` (as in ``docs/dance_metrics.md``).

    >>> print(metric_table().splitlines()[0])
    | metric | family | needs | what | reproduces |
    """
    lines = ["| metric | family | needs | what | reproduces |", "|---|---|---|---|---|"]
    lines += [f"| `{m.name}` | {m.family} | {m.needs} | {m.description} | {m.reference} |"
              for m in DANCE_METRICS.values()]
    return "\n".join(lines)
