"""``motionkit eval --format html``: one self-contained evaluation report.

The file needs no network and no other file: images are inline ``data:`` PNGs,
the table sorter is a few lines of inline JavaScript, tables are built with
pandas (``DataFrame.to_html``, which escapes every cell).  Sections: summary
table, sortable per-sequence table, per-sequence beat plot
(:func:`motionkit.viz.plot_beats`, the quantities the BAS used) and thumbnail
filmstrip, and the provenance block (the result's ``info``, with versions).
"""

from __future__ import annotations

import base64
import datetime
import html
import io
from pathlib import Path
from typing import Optional

import numpy as np

from .. import __version__

__all__ = ["html_report", "write_html_report", "html_table", "png_data_uri", "provenance_of", "REPORT_STYLE",
           "SORTABLE_TABLES_SCRIPT"]

#: The report's CSS (``eval --format html``, ``study score --format html``): one look for every report.
REPORT_STYLE = """
body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:24px;color:#222;max-width:1200px}
h1{font-size:22px}h2{font-size:18px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:28px}
table{border-collapse:collapse;font-size:13px;margin:8px 0}th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#eef}table.sortable th{cursor:pointer}table.sortable th:after{content:" \\2195";color:#999}
td:first-child,th:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd;margin:4px 0}
.seq{margin-bottom:18px}.small{color:#666;font-size:12px}
"""
# Click a header to sort by that column (numbers before text); click again to reverse.
# report.html#sort=bas opens it sorted by that column (and lets a headless browser test the sorter).
SORTABLE_TABLES_SCRIPT = """
document.querySelectorAll('table.sortable').forEach(function(t){
 t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){
  var body=t.tBodies[0],rows=Array.from(body.rows),asc=th.dataset.asc!=='1';th.dataset.asc=asc?'1':'0';
  var key=function(r){var s=r.cells[i].textContent.trim(),n=parseFloat(s);return isNaN(n)?s:n;};
  rows.sort(function(a,b){var x=key(a),y=key(b);if(typeof x!==typeof y){return typeof x==='number'?-1:1;}
   return (x<y?-1:x>y?1:0)*(asc?1:-1);});rows.forEach(function(r){body.appendChild(r);});});});});
var wanted=location.hash.match(/sort=([^&]+)/);
if(wanted){document.querySelectorAll('table.sortable th').forEach(function(th){
 if(th.textContent.trim()===decodeURIComponent(wanted[1])){th.click();}});}
"""


def png_data_uri(figure_or_rgba) -> str:
    """A matplotlib figure (80 dpi) or an RGBA array as a ``data:image/png;base64,...`` URI."""
    buffer = io.BytesIO()
    if isinstance(figure_or_rgba, np.ndarray):
        from matplotlib.image import imsave

        imsave(buffer, figure_or_rgba, format="png")
    else:
        figure_or_rgba.savefig(buffer, format="png", dpi=80)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def html_table(frame, *, sortable: bool, table_id: str) -> str:
    """A pandas DataFrame as an escaped HTML table (floats to 4 decimals; ``sortable``: by
    :data:`SORTABLE_TABLES_SCRIPT`)."""
    classes = ["sortable"] if sortable else []
    return frame.to_html(index=False, table_id=table_id, classes=classes, border=0, na_rep="nan",
                         float_format=lambda v: f"{v:.4f}")


def _version(distribution: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "not installed"


def provenance_of(info: dict) -> dict:
    """The provenance block of a report: ``info`` plus the motionkit and library versions and the time."""
    block = {str(k): v for k, v in (info or {}).items()}
    block["motionkit"] = __version__
    names = ("numpy", "scipy", "librosa", "matplotlib")
    block[" / ".join(names)] = " / ".join(_version(name) for name in names)
    block["generated (UTC)"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
    return block


def _prediction_files(pred_dir) -> dict:
    return {p.name.split(".", 1)[0]: p for p in sorted(Path(pred_dir).glob("*.npy"))} if pred_dir else {}


def _sequence_section(clip: str, path: Path, *, music_dir, fps, protocol, input_kind, beat_cache: dict) -> str:
    from ..evaluation.dance import load_prediction
    from .beats_plot import beat_alignment, beats_of_music_file, find_music, plot_beats
    from .motion_input import load_motion
    from .render import render_filmstrip

    parts = [f'<div class="seq" id="seq-{html.escape(clip)}"><h3>{html.escape(clip)}</h3>']
    if music_dir is not None:
        joints, _ = load_prediction(path, fps=fps, kind=input_kind)
        music = find_music(music_dir, clip)
        if music not in beat_cache:
            beat_cache[music] = beats_of_music_file(music, protocol=protocol, clip_id=clip)
        figure = plot_beats(beat_alignment(joints, beat_cache[music], protocol=protocol), title=clip)
        parts.append(f'<img class="beats" alt="beat alignment of {html.escape(clip)}" src="{png_data_uri(figure)}">')
    strip = render_filmstrip(load_motion(path, fps=fps, kind=input_kind), None, count=6, fps=fps, panel_pixels=160)
    parts.append(f'<img class="filmstrip" alt="filmstrip of {html.escape(clip)}" src="{png_data_uri(strip)}">')
    parts.append("</div>")
    return "\n".join(parts)


def html_report(
    result: dict,
    *,
    pred_dir=None,
    music_dir=None,
    fps: float = 20.0,
    protocol: str = "bailando",
    input_kind: str = "auto",
    max_sequences: int = 50,
    title: str = "motionkit evaluation report",
    figures: Optional[dict] = None,
) -> str:
    """The report of an ``evaluate_dance`` / ``evaluate_embeddings`` result as one HTML string.

    Parameters
    ----------
    result : dict
        ``{"summary", "per_sequence", "info"}`` (see :mod:`motionkit.report`).
    pred_dir, music_dir : path, optional
        The folders the result was computed from; with ``pred_dir`` every
        sequence (the first ``max_sequences``) gets a filmstrip, with
        ``music_dir`` also a beat plot.  Options as given to ``evaluate_dance``.
    figures : dict, optional
        Clip id -> matplotlib figures drawn under "Beats" (the co-speech report's
        :func:`motionkit.viz.speech_beats_plot.plot_speech_beats`).
    """
    import pandas as pd

    summary = pd.DataFrame(list(result.get("summary", {}).items()), columns=["metric", "value"])
    body = [f"<h1>{html.escape(title)}</h1>", "<h2>Summary</h2>", html_table(summary, sortable=False, table_id="summary")]
    rows = result.get("per_sequence") or []
    if rows:
        body += ["<h2>Per sequence</h2>", '<p class="small">Click a column header to sort.</p>',
                 html_table(pd.DataFrame([_cells(row) for row in rows]), sortable=True, table_id="per-sequence")]
    files = _prediction_files(pred_dir)
    shown = [row["id"] for row in rows if row.get("id") in files][:max_sequences]
    if shown:
        body.append("<h2>Sequences</h2>")
        if len(rows) > len(shown):
            body.append(f'<p class="small">First {len(shown)} of {len(rows)} sequences.</p>')
        cache: dict = {}
        body += [_sequence_section(c, files[c], music_dir=music_dir, fps=fps, protocol=protocol,
                                   input_kind=input_kind, beat_cache=cache) for c in shown]
    if figures:
        body.append("<h2>Beats</h2>")
        body += [f'<div class="seq" id="beats-{html.escape(clip)}"><h3>{html.escape(clip)}</h3>'
                 + "".join(f'<img class="beats" alt="beats of {html.escape(clip)}" src="{png_data_uri(f)}">'
                           for f in clip_figures) + "</div>"
                 for clip, clip_figures in list(figures.items())[:max_sequences]]
    provenance = pd.DataFrame([(k, str(v)) for k, v in provenance_of(result.get("info", {})).items()],
                              columns=["setting", "value"])
    body += ["<h2>Provenance</h2>", html_table(provenance, sortable=False, table_id="provenance")]
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{REPORT_STYLE}</style></head><body>\n" + "\n".join(body)
            + f"\n<script>{SORTABLE_TABLES_SCRIPT}</script></body></html>\n")


def _cells(row: dict) -> dict:
    """A per-sequence row as table cells: lists (the clip's warnings) as one "; "-joined text."""
    return {key: "; ".join(map(str, value)) if isinstance(value, (list, tuple)) else value
            for key, value in row.items()}


def write_html_report(path, result: dict, **options) -> Path:
    """:func:`html_report` written atomically to ``path`` (refused through a symlink)."""
    from ..io import atomic_output

    path = Path(path)
    text = html_report(result, **options)
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
