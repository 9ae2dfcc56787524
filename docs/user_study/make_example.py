"""The worked example of docs/user_study.md: a study of the demo corpus against an off-beat, jittery copy.

Usage::

    motionkit demo --workdir /tmp/demo
    python docs/user_study/make_example.py --demo /tmp/demo [--out docs/user_study]

Method ``demo`` is the demo corpus's converted dances (``out/new_joint_vecs``); method
``offbeat`` is the same dances delayed by 0.3 s (the first pose held) with 1.5 cm of
Gaussian joint jitter.  The study compares 5 of the clips (plus a repeated pair and an
attention check).  One rater answers in headless Chromium driven by selenium (the
screenshots); eleven more are simulated in Python with known preferences (two of them
fail the attention check), and ``motionkit study score`` scores all twelve.  Needs
Chromium, chromedriver and selenium.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

from motionkit.study import make_study, parse_questions, rater_plan

DELAY_FRAMES = 6  # 0.3 s at 20 FPS
JITTER_M = 0.015


def save_small(path: Path, out: Path, width: int | None = None) -> None:
    image = Image.open(path).convert("RGB")
    if width is not None and image.width > width:
        image = image.resize((width, round(image.height * width / image.width)), Image.LANCZOS)
    image.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)
    print(f"{out}: {out.stat().st_size / 1024:.0f} kB")


def offbeat_copy(demo_out: Path, folder: Path) -> None:
    """The demo's joints delayed by DELAY_FRAMES (first pose held) with seeded jitter."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    for path in sorted((demo_out / "new_joints").glob("*.npy")):
        joints = np.load(path)
        delayed = np.concatenate([np.repeat(joints[:1], DELAY_FRAMES, axis=0), joints[:-DELAY_FRAMES]])
        np.save(folder / path.name, (delayed + rng.normal(scale=JITTER_M, size=delayed.shape)).astype(np.float32))


def browser(downloads: Path, profile: str):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--autoplay-policy=no-user-gesture-required", "--mute-audio", "--window-size=900,980",
                 "--hide-scrollbars", f"--user-data-dir={profile}"):
        options.add_argument(flag)
    session = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    session.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
    session.set_script_timeout(120)
    return session


def side(video: dict, role: str) -> str:
    return "left" if video["left"] == role else "right"


def browser_rater(page: Path, key: dict, shots: Path, downloads: Path) -> Path:
    """Rater ``demo-rater`` answers in Chromium (prefers demo on beat and quality, offbeat on text)."""
    from selenium.webdriver.common.by import By

    preference = {"beat": "a", "text": "b", "quality": "a"}
    by_file = {v["file"]: (t, v) for t in key["trials"] for v in t["videos"]}
    with tempfile.TemporaryDirectory() as profile:
        session = browser(downloads, profile)
        try:
            session.get(page.resolve().as_uri())
            session.find_element(By.ID, "rater").send_keys("demo-rater")
            session.save_screenshot(str(shots / "welcome.png"))
            session.find_element(By.ID, "start").click()
            for screen in range(len(key["trials"])):
                if screen == 0:
                    time.sleep(1.0)  # mid-video: the choices are still locked
                    session.save_screenshot(str(shots / "locked.png"))
                session.execute_script("document.getElementById('video').playbackRate = 4;")
                session.execute_async_script(
                    "var done = arguments[0], v = document.getElementById('video');"
                    "if (v.ended) { done(); } else { v.addEventListener('ended', function () { done(); }); }")
                trial, video = by_file[session.execute_script("return document.getElementById('video').getAttribute('src')")]
                for question, role in preference.items():
                    role = "real" if trial["kind"] == "catch" else role
                    session.find_element(By.CSS_SELECTOR, f'input[name="q-{question}"][value="{side(video, role)}"]').click()
                if screen == 0:
                    session.execute_script("var v = document.getElementById('video'); v.currentTime = v.duration * 0.55;")
                    time.sleep(0.5)
                    session.save_screenshot(str(shots / "trial.png"))
                session.find_element(By.ID, "next").click()
            session.find_element(By.ID, "download").click()
            deadline = time.monotonic() + 30
            while not list(downloads.glob("*.json")) and time.monotonic() < deadline:
                time.sleep(0.1)
            session.save_screenshot(str(shots / "done.png"))
        finally:
            session.quit()
    return next(downloads.glob("*.json"))


def simulated_raters(key: dict, folder: Path) -> None:
    """Eleven raters with known preferences for demo (a): beat 0.85, text 0.5, quality 0.8.
    Raters sim-09 and sim-10 pick the frozen motion on the attention check."""
    rng = np.random.default_rng(7)
    preference = {"beat": 0.85, "text": 0.5, "quality": 0.8}
    for number in range(11):
        rater, attentive = f"sim-{number:02d}", number < 9
        chosen = {(t["trial"], q): ("a" if rng.random() < preference[q] else "b")
                  for t in key["trials"] if t["kind"] == "pair" for q in preference}
        records = []
        for position, (index, pick) in enumerate(rater_plan(key["study_id"], rater, key["trials"]), start=1):
            trial = key["trials"][index]
            video = trial["videos"][pick]
            if trial["kind"] == "catch":
                answers = {q: side(video, "real" if attentive else "frozen") for q in preference}
            else:
                source = trial["repeat_of"] or trial["trial"]
                answers = {q: side(video, chosen[source, q]) for q in preference}
            records.append({"trial": trial["trial"], "shown_as": position, "video": video["file"],
                            "answers": answers, "watched": 1.0, "seconds_on_trial": round(rng.uniform(8, 20), 1)})
        document = {"format": "motionkit-study-answers", "version": 1, "study_id": key["study_id"], "rater": rater,
                    "trials": records}
        (folder / f"answers-{rater}.json").write_text(json.dumps(document, indent=1), encoding="utf-8")


def screenshot_report(report: Path, out: Path) -> None:
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        "--hide-scrollbars", f"--user-data-dir={profile}", f"--screenshot={out}",
                        "--window-size=1100,1500", report.resolve().as_uri()], check=True, capture_output=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--demo", type=Path, required=True, help="WORKDIR of `motionkit demo`")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="motionkit-study-example-"))
    offbeat_copy(args.demo / "out", work / "offbeat")
    folder = make_study(work / "study", args.demo / "out", work / "offbeat", questions=parse_questions("beat,text,quality"),
                        music=args.demo / "aist" / "music", texts=args.demo / "out" / "texts",
                        names={"a": "demo", "b": "offbeat"}, seed=26, pairs=5, seconds=8.0, size=320,
                        title="Which dance is better?")
    key = json.loads(folder.key.read_text())
    answers = work / "answers"
    answers.mkdir()
    shots = work / "shots"
    shots.mkdir()
    shutil.copy(browser_rater(folder.page, key, shots, work / "downloads"), answers)
    simulated_raters(key, answers)
    score = [sys.executable, "-m", "motionkit_cli.main", "study", "score", str(folder.key), str(answers)]
    print(subprocess.run(score, check=True, capture_output=True, text=True).stdout)
    subprocess.run([*score, "--format", "html", "--out", str(work / "score.html")], check=True)
    screenshot_report(work / "score.html", shots / "score.png")
    for name, width in (("welcome", 700), ("locked", 700), ("trial", 700), ("done", 700), ("score", 900)):
        save_small(shots / f"{name}.png", args.out / f"{name}.png", width)
    print(f"study folder: {folder.out}")


if __name__ == "__main__":
    main()
