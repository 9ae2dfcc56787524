"""The HTML report: self-contained, its tables and images present, and what a real browser shows."""

from __future__ import annotations

import base64
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from motionkit.evaluation.dance import evaluate_dance  # noqa: E402
from motionkit.viz.html_report import html_report, write_html_report  # noqa: E402

CLIPS = ("gBR_sBM_cAll_d04_mBR2_ch08", "gJS_sBM_cAll_d03_mJS2_ch07")


class Page(HTMLParser):
    """Tables (id -> rows of cell texts) and image sources of an HTML page."""

    def __init__(self, text: str):
        super().__init__()
        self.tables, self.images, self.links = {}, [], []
        self._table = self._row = self._cell = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table":
            self._table = self.tables.setdefault(attrs.get("id"), [])
        elif tag == "tr" and self._table is not None:
            self._row = []
            self._table.append(self._row)
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []
        elif tag == "img":
            self.images.append(attrs)
        for key in ("href", "src"):
            if key in attrs and tag != "img":
                self.links.append(attrs[key])

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def scored(aistpp_dir, tmp_path_factory):
    """Two real AIST++ dances (FK joints at 20 FPS) scored for BAS and PFC against beat grids."""
    from motionkit.body.kinematics import smpl_joints
    from motionkit.body.safe_pickle import safe_load_pickle
    from motionkit.features import resample

    root = tmp_path_factory.mktemp("report")
    (root / "pred").mkdir()
    (root / "music").mkdir()
    for step, clip in zip((30.0, 25.0), CLIPS):
        data = safe_load_pickle((aistpp_dir / "motions" / f"{clip}.pkl").read_bytes())
        trans = np.asarray(data["smpl_trans"], float) / float(np.asarray(data["smpl_scaling"]).ravel()[0])
        joints = smpl_joints(np.asarray(data["smpl_poses"], float), translation=trans)
        np.save(root / "pred" / f"{clip}.npy", resample(joints, 60, 20).astype(np.float32))
        np.save(root / "music" / f"{clip}.npy", np.arange(10.0, 570.0, step))
    result = evaluate_dance(root / "pred", music_dir=root / "music", metrics=["bas", "pfc"])
    path = write_html_report(root / "report.html", result, pred_dir=root / "pred", music_dir=root / "music")
    return result, path


def test_report_holds_the_tables_and_inline_images(scored):
    result, path = scored
    page = Page(path.read_text(encoding="utf-8"))
    summary = dict(page.tables["summary"][1:])
    assert float(summary["bas"]) == pytest.approx(result["summary"]["bas"], abs=5e-5)
    rows = page.tables["per-sequence"]
    header = rows[0]
    assert {"id", "bas", "pfc"} <= set(header)
    assert sorted(r[header.index("id")] for r in rows[1:]) == sorted(CLIPS)
    # Per-clip warnings read as text, not as a Python list ("[]").
    warnings_by_id = {r[header.index("id")]: r[header.index("warnings")] for r in rows[1:]}
    expected = {row["id"]: "; ".join(row["warnings"]) for row in result["per_sequence"]}
    assert warnings_by_id == expected and "[]" not in warnings_by_id.values()
    provenance = dict(page.tables["provenance"][1:])
    assert provenance["protocol"] == "bailando" and provenance["bas_variant"].startswith("bailando")
    kinds = sorted(image["class"] for image in page.images)
    assert kinds == ["beats", "beats", "filmstrip", "filmstrip"]
    for image in page.images:
        assert image["src"].startswith("data:image/png;base64,")
        assert base64.b64decode(image["src"].split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert page.links == []  # nothing to fetch: the file works from an e-mail attachment
    assert "http://" not in path.read_text() and "https://" not in path.read_text()


def test_report_escapes_what_it_is_given():
    text = html_report({"summary": {"<b>x</b>": 1.0}, "per_sequence": [{"id": "<script>alert(1)</script>"}],
                        "info": {"note": "<img src=x>"}})
    assert "<script>alert(1)" not in text and "<img src=x>" not in text
    assert "&lt;script&gt;" in text


def browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def run_browser(*args) -> subprocess.CompletedProcess:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync"]
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([browser(), *flags, f"--user-data-dir={profile}", *args], capture_output=True,
                              timeout=120, text=True)


@pytest.mark.slow
@pytest.mark.skipif(browser() is None, reason="no Chromium on this machine (Debian: apt-get install chromium)")
def test_report_in_a_real_browser(scored, tmp_path):
    result, path = scored
    by_bas = sorted(result["per_sequence"], key=lambda row: row["bas"])
    dom = run_browser("--dump-dom", f"file://{path.resolve()}#sort=bas")
    assert dom.returncode == 0, dom.stderr[-500:]
    page = Page(dom.stdout)
    assert set(page.tables) >= {"summary", "per-sequence", "provenance"}
    rows = page.tables["per-sequence"]
    # The inline sorter ran in the browser: rows in increasing BAS.
    assert [r[rows[0].index("id")] for r in rows[1:]] == [row["id"] for row in by_bas]
    assert len([i for i in page.images if i["src"].startswith("data:image/png")]) == 4
    shot = tmp_path / "report.png"
    run = run_browser(f"--screenshot={shot}", "--window-size=1280,2000", f"file://{path.resolve()}")
    assert run.returncode == 0 and shot.is_file(), run.stderr[-500:]
    from matplotlib.image import imread

    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (2000, 1280)
    not_white = (pixels < 0.9).any(axis=-1)
    assert 0.02 < not_white.mean() < 0.9  # text, tables and pictures, not a blank page
    colourful = (pixels.max(axis=-1) - pixels.min(axis=-1)) > 0.3
    assert colourful.sum() > 2000  # the red / blue skeletons and the beat plots rendered
