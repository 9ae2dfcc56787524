"""Render metric results as a table, JSON or CSV (shared by every ``motionkit eval``).

A result is a plain dict::

    {"summary": {"fid_k": 31.2, ...},          # metric name -> float
     "per_sequence": [{"id": "x", "bas": 0.21}, ...],   # optional rows
     "info": {"protocol": "bailando", ...}}     # optional settings to report

so that the CLI and library users see the same numbers.
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Literal

from .util import valid_choice


def _fmt(value) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return f"{value:.4f}"
    return str(value)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 1) == 0:
        value = value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def format_table(result: dict) -> str:
    """A human-readable two-column table of ``result['summary']`` plus its info."""
    summary = result.get("summary", {})
    rows = [(str(k), _fmt(v)) for k, v in summary.items()]
    width = max([len("metric")] + [len(k) for k, _ in rows])
    vwidth = max([len("value")] + [len(v) for _, v in rows])
    lines = [f"{'metric':<{width}}  {'value':>{vwidth}}", f"{'-' * width}  {'-' * vwidth}"]
    lines += [f"{k:<{width}}  {v:>{vwidth}}" for k, v in rows]
    info = result.get("info") or {}
    if info:
        lines.append("")
        lines += [f"{k}: {_fmt(v)}" for k, v in info.items()]
    return "\n".join(lines)


def format_json(result: dict) -> str:
    """The whole result (summary, per-sequence rows, info) as JSON."""
    return json.dumps(_jsonable(result), indent=2, sort_keys=False)


def format_csv(result: dict) -> str:
    """``metric,value`` rows of the summary."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["metric", "value"])
    for key, value in result.get("summary", {}).items():
        writer.writerow([key, _jsonable(value)])
    # Callers print with a trailing newline of their own.
    return buffer.getvalue().rstrip("\n")


def render(result: dict, fmt: Literal["table", "json", "csv"] = "table") -> str:
    """Render ``result`` as ``"table"``, ``"json"`` or ``"csv"``.

    >>> print(render({"summary": {"fid_k": 31.25}, "info": {"protocol": "bailando"}}, "csv"))
    metric,value
    fid_k,31.25
    """
    formatters = {"table": format_table, "json": format_json, "csv": format_csv}
    return formatters[valid_choice(fmt, tuple(formatters), name="format")](result)
