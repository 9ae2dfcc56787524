"""The score of a study as a table (the paper's row of win rates, then the details), JSON, CSV or HTML.

The HTML file has the look of ``motionkit eval --format html`` (its style, its
pandas tables with every cell escaped, the same provenance block) and a chart of
the win rates with their intervals, inline: no file, font or script is fetched.
"""

from __future__ import annotations

import csv
import html
import io
import math

from ..report import _jsonable

__all__ = ["paper_table", "format_score", "score_html", "CSV_COLUMNS"]

CSV_COLUMNS = ("question", "aspect", "n", "wins", "win_rate", "ci_low", "ci_high", "p_sign", "raters_a", "raters_b",
               "raters_tied", "p_sign_raters")


def _percent(value) -> str:
    return "nan" if value is None or math.isnan(value) else f"{100 * value:.1f}%"


def paper_table(result: dict) -> str:
    """The paper's table: one row, method a's win rate against method b per aspect.

    >>> print(paper_table({"per_question": [{"aspect": "Beat alignment", "win_rate": 0.723}],
    ...                    "info": {"method_a": "MCM", "method_b": "TM2D"}}))
    | Method (win rate vs TM2D) | Beat alignment |
    |---|---|
    | MCM | 72.3% |
    """
    rows = result["per_question"]
    head = [f"Method (win rate vs {result['info']['method_b']})"] + [r["aspect"] for r in rows]
    body = [result["info"]["method_a"]] + [_percent(r["win_rate"]) for r in rows]
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head), "| " + " | ".join(body) + " |"])


def _details(result: dict) -> str:
    lines = [f"{'aspect':<18} {'win rate':>8} {'95% CI' if result['info']['confidence'] == 0.95 else 'CI':>15} "
             f"{'n':>5} {'p (sign)':>9} {'raters a/b/tie':>15} {'p (raters)':>10}"]
    for r in result["per_question"]:
        interval = f"[{_percent(r['ci_low'])}, {_percent(r['ci_high'])}]"
        lines.append(f"{r['aspect']:<18} {_percent(r['win_rate']):>8} {interval:>15} {r['n']:>5} {r['p_sign']:>9.3g} "
                     f"{str(r['raters_a']) + '/' + str(r['raters_b']) + '/' + str(r['raters_tied']):>15} "
                     f"{r['p_sign_raters']:>10.3g}")
    return "\n".join(lines)


def _text(result: dict) -> str:
    summary = "\n".join(f"  {name}: {value:.3f}" if isinstance(value, float) else f"  {name}: {value}"
                        for name, value in result["summary"].items())
    raters = "\n".join(
        f"  {r['rater']:<20} {'included' if r['included'] else 'EXCLUDED (' + r['excluded_for'] + ')':<28} "
        f"attention {r['attention_passed']}  consistency {r['consistency']:.2f}  left {r['left_share']:.2f}"
        + ("" if r["follows_plan"] else "  (order differs from the rater's seeded plan)")
        for r in result["per_rater"])
    invalid = "".join(f"\n  invalid: {row['error']}" for row in result["invalid"])
    return (paper_table(result) + "\n\n" + _details(result) + "\n\n" + f"{result['info']['interval']}; "
            f"{result['info']['sign_test']}.\n\nraters:\n{summary}\n{raters}{invalid}")


def _csv(result: dict) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in result["per_question"]:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def format_score(result: dict, fmt: str) -> str:
    """``result`` of :func:`motionkit.study.score_study` as ``"table"``, ``"json"``, ``"csv"`` or ``"html"``."""
    import json

    if fmt == "json":
        return json.dumps(_jsonable(result), indent=2, sort_keys=False)
    if fmt == "csv":
        return _csv(result)
    if fmt == "html":
        return score_html(result)
    return _text(result)


def _chart(result: dict) -> str:
    from matplotlib.figure import Figure

    from ..viz.html_report import png_data_uri

    rows = result["per_question"]
    figure = Figure(figsize=(1.6 + 1.5 * len(rows), 3.2), dpi=100)
    ax = figure.add_subplot(1, 1, 1)
    rates = [100 * r["win_rate"] for r in rows]
    low = [100 * (r["win_rate"] - r["ci_low"]) for r in rows]
    high = [100 * (r["ci_high"] - r["win_rate"]) for r in rows]
    ax.bar(range(len(rows)), rates, color="#4c72b0", width=0.6, yerr=[low, high], capsize=6, ecolor="#222")
    ax.axhline(50, color="#c44", lw=1, ls="--")
    ax.set_xticks(range(len(rows)), [r["aspect"] for r in rows])
    ax.set_ylim(0, 100)
    ax.set_ylabel(f"win rate of {result['info']['method_a']} (%)")
    ax.set_title(f"{result['info']['method_a']} vs {result['info']['method_b']}", fontsize=10)
    figure.tight_layout()
    return f'<img class="chart" alt="win rates with intervals" src="{png_data_uri(figure)}">'


def _cells(rows, *, files: bool = False) -> list:
    """Rows as display cells: p-values in scientific notation (4 decimals would show 0.0000),
    counts as integers, files by name (the full paths are in the JSON)."""
    from pathlib import Path

    shown = []
    for row in rows:
        cells = {}
        for name, value in row.items():
            if name.startswith("p_sign") and isinstance(value, float):
                value = f"{value:.3g}"
            elif name == "file" and files:
                value = Path(value).name
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                value = f"{value:.4f}" if isinstance(value, float) else str(value)
            cells[name] = value
        shown.append(cells)
    return shown


def score_html(result: dict, *, title: str = "motionkit user study") -> str:
    """The score as one self-contained HTML page (the look of ``eval --format html``)."""
    import pandas as pd

    # The look of the evaluation report: its style, sorter, table and provenance helpers.
    from ..viz.html_report import SORTABLE_TABLES_SCRIPT, REPORT_STYLE, html_table, provenance_of

    def table(rows, table_id, sortable=False, files=False, columns=None):
        frame = pd.DataFrame(_cells(rows, files=files), columns=columns)
        return html_table(frame, sortable=sortable, table_id=table_id)

    info = result["info"]
    paper = [{f"Method (win rate vs {info['method_b']})": info["method_a"],
              **{r["aspect"]: _percent(r["win_rate"]) for r in result["per_question"]}}]
    summary = [{"raters": name, "count": f"{value:.3f}" if isinstance(value, float) else str(value)}
               for name, value in result["summary"].items()]
    body = [f"<h1>{html.escape(title)}</h1>", "<h2>Win rates</h2>", table(paper, "paper"), _chart(result),
            f'<p class="small">{html.escape(info["interval"])}; {html.escape(info["sign_test"])}.</p>',
            "<h2>Per question</h2>", table(result["per_question"], "per-question"),
            "<h2>Raters</h2>", table(summary, "summary"), table(result["per_rater"], "per-rater", True, True)]
    if result["invalid"]:
        body.append(table(result["invalid"], "invalid", files=True))
    body += ["<h2>Per clip</h2>", table(result["per_clip"], "per-clip", True)]
    provenance = [{"setting": k, "value": str(v)} for k, v in provenance_of(info).items()]
    body += ["<h2>Provenance</h2>", table(provenance, "provenance")]
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{REPORT_STYLE}</style></head><body>\n" + "\n".join(body) + f"\n<script>{SORTABLE_TABLES_SCRIPT}</script></body></html>\n")
