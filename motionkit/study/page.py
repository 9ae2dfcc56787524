"""The study page: one static HTML file (inline style and script) beside its ``videos/`` folder.

It opens from ``file://`` (a USB stick) or any static host: nothing is fetched
from the network, nothing needs a server.  What it holds is what a rater may
know: the study id, the questions, and per trial the text and two video paths;
never a method name, a clip id, a trial kind or which side is which.

Flow: the rater types their code (it seeds their order and sides,
:mod:`motionkit.study.rater_order`), answers one screen per trial (a video,
one forced choice left / right per question; with ``require_watch`` the
choices open once the video has played to its end), and at the end downloads
``answers-STUDY-RATER.json`` (also shown as text to copy).
"""

from __future__ import annotations

import html
import json

from .page_assets import SCRIPT, STYLE
from .plan import PAGE_FORMAT, StudyPlan

__all__ = ["page_data", "study_page", "DEFAULT_INSTRUCTIONS"]

DEFAULT_INSTRUCTIONS = (
    "Each screen shows two motions side by side{context}.",
    "Watch the video, then answer every question by choosing the left or the right motion. "
    "There are no right answers: choose what you see, even when the difference is small.",
    "At the end, download your answers and send the file to the person running the study.",
)


def _context(plan: StudyPlan) -> str:
    music = any(c.music is not None for c in plan.clips.values())
    text = any(t.text for t in plan.trials)
    return {(True, True): ", with the music they dance to and the text they were made from",
            (True, False): ", with the music they dance to", (False, True): ", with the text they were made from",
            (False, False): ""}[music, text]


def page_data(plan: StudyPlan, *, title: str, require_watch: bool) -> dict:
    """What the page's script reads: ids, questions, and per trial its text and two video paths."""
    return {
        "format": PAGE_FORMAT,
        "version": 1,
        "study_id": plan.study_id,
        "title": title,
        "require_watch": bool(require_watch),
        "questions": [{"name": q.name, "text": q.text} for q in plan.questions],
        "trials": plan.page_trials(),
    }


def _script_json(value) -> str:
    """JSON safe inside ``<script type="application/json">`` (no ``</script>``, no ``<!--``)."""
    return json.dumps(value, ensure_ascii=True, sort_keys=True).replace("<", "\\u003c").replace(">", "\\u003e")


def study_page(plan: StudyPlan, *, title: str = "Which motion is better?", instructions=DEFAULT_INSTRUCTIONS,
               require_watch: bool = True) -> str:
    """The page of ``plan`` as one HTML string (every text escaped; ``{context}`` in an instruction
    becomes what the screens show besides the motions: the music, the text)."""
    paragraphs = "".join(f"<p>{html.escape(p.replace('{context}', _context(plan)))}</p>" for p in instructions)
    data = _script_json(page_data(plan, title=title, require_watch=require_watch))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>
<style>{STYLE}</style></head>
<body><main>
<h1>{html.escape(title)}</h1>
<section id="welcome">
<div class="instructions">{paragraphs}</div>
<label class="code">Your rater code<input id="rater" type="text" autocomplete="off" spellcheck="false"></label>
<button id="start" type="button">Start</button>
<p id="rater-error" class="error"></p>
</section>
<section id="trial" hidden>
<p id="progress"></p>
<p id="prompt" class="prompt" hidden></p>
<div class="stage"><video id="video" controls playsinline preload="auto"></video>
<div class="sides"><span>Left</span><span>Right</span></div></div>
<p id="watch-note" class="small"></p>
<form id="questions"></form>
<button id="next" type="button" disabled>Next</button>
</section>
<section id="done" hidden>
<p>Thank you: every comparison is answered. Download your answers and send the file to the person
running the study.</p>
<button id="download" type="button">Download answers</button>
<p id="download-note" class="small"></p>
<details><summary>Show the answers as text (to copy if the download does not work)</summary>
<textarea id="answers-text" readonly></textarea></details>
</section>
</main>
<script type="application/json" id="study-data">{data}</script>
<script>{SCRIPT}</script>
</body></html>
"""
