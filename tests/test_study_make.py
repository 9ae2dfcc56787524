"""``study make`` on tiny real renders: the folder, the videos' sides against the key, blinding (page,
file names, video metadata), refusals; and the page in a real headless Chromium driven by selenium."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("matplotlib")

from motionkit.study import rater_plan, score_study  # noqa: E402
from motionkit.synthetic import click_track, jumping, standing, walking, write_wav  # noqa: E402
from motionkit_cli.main import cli  # noqa: E402

FRAMES = 24  # 1.2 s at 20 FPS
VIDEO_WIDTH = 192  # two 96-pixel panels
CLIPS = ("uvw01", "uvw02")
SECRETS = ("methodalpha", "methodbeta", "groundtruthdir", "SecretModelA", "SecretModelB", *CLIPS)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Method a walks, method b stands still, the ground truth jumps; music and texts for both clips."""
    root = tmp_path_factory.mktemp("studymake")
    for name in ("methodalpha", "methodbeta", "groundtruthdir", "music", "texts"):
        (root / name).mkdir()
    for i, clip in enumerate(CLIPS):
        np.save(root / "methodalpha" / f"{clip}.npy", walking(FRAMES, seed=i).astype(np.float32))
        np.save(root / "methodbeta" / f"{clip}.npy", standing(FRAMES + 5, seed=i).astype(np.float32))
        np.save(root / "groundtruthdir" / f"{clip}.npy", jumping(FRAMES, seed=i).astype(np.float32))
        write_wav(root / "music" / f"{clip}.wav", click_track(2.0, bpm=120, seed=i), 16000)
        (root / "texts" / f"{clip}.txt").write_text(f"a person walks forward number {i}#a/DET#0.0#0.0\n")
    args = ["study", "make", "--a", str(root / "methodalpha"), "--b", str(root / "methodbeta"),
            "--gt", str(root / "groundtruthdir"), "--music", str(root / "music"), "--texts", str(root / "texts"),
            "--a-name", "SecretModelA", "--b-name", "SecretModelB", "--seed", "4", "--size", "96",
            "--out", str(root / "study")]
    run = CliRunner().invoke(cli, args)
    assert run.exit_code == 0, run.output
    return root, args, json.loads((root / "study" / "key.json").read_text())


def ffmpeg() -> str:
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def frames_of(path: Path, size=(192, 96)) -> np.ndarray:
    """All frames (N, H, W, 3) of a video, decoded by ffmpeg."""
    raw = subprocess.run([ffmpeg(), "-v", "error", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, size[1], size[0], 3).astype(np.int16)


def test_folder_layout_and_key(made):
    root, _, key = made
    study = root / "study"
    assert sorted(p.name for p in study.iterdir()) == ["README.txt", "key.json", "page"]
    assert sorted(p.name for p in (study / "page").iterdir()) == ["index.html", "videos"]
    kinds = sorted(t["kind"] for t in key["trials"])
    assert kinds == ["catch", "pair", "pair", "repeat"]
    files = sorted(p.name for p in (study / "page" / "videos").iterdir())
    assert files == sorted(v["file"].split("/")[1] for t in key["trials"] for v in t["videos"])
    assert all(re.fullmatch(r"[0-9a-f]{10}\.mp4", name) for name in files)
    assert key["methods"] == {"a": "SecretModelA", "b": "SecretModelB", "gt": "groundtruthdir"}


def moving_side(video: Path) -> str:
    """Which half of the picture changes over the clip (the motion that moves)."""
    frames = frames_of(video)
    change = np.abs(np.diff(frames, axis=0)).sum(axis=(0, 1, 3))
    half = frames.shape[2] // 2
    return "left" if change[:half].sum() > change[half:].sum() else "right"


def test_videos_show_what_the_key_says(made):
    # a walks and b stands still: the moving half is where the key puts a (the real motion on a catch trial).
    root, _, key = made
    videos = root / "study" / "page"
    for trial in key["trials"]:
        mover = "real" if trial["kind"] == "catch" else "a"
        for video in trial["videos"]:
            assert moving_side(videos / video["file"]) == ("left" if video["left"] == mover else "right"), trial
        first, second = (frames_of(videos / v["file"]) for v in trial["videos"])
        # the two videos of a trial are the same pictures with the halves swapped
        assert first.shape == second.shape == (FRAMES, 96, 192, 3)
        swapped = np.concatenate([second[:, :, 96:], second[:, :, :96]], axis=2)
        assert np.abs(first - swapped).mean() < 2.0
    repeat = next(t for t in key["trials"] if t["kind"] == "repeat")
    original = next(t for t in key["trials"] if t["trial"] == repeat["repeat_of"])
    assert {v["sha256"] for v in repeat["videos"]} == {v["sha256"] for v in original["videos"]}


def test_nothing_the_raters_get_names_a_method(made):
    root, _, key = made
    page = root / "study" / "page"
    text = (page / "index.html").read_text()
    names = [p.name for p in page.rglob("*")]
    for secret in SECRETS:
        assert secret.lower() not in text.lower() and not any(secret.lower() in n.lower() for n in names), secret
    for video in (page / "videos").iterdir():
        header = subprocess.run([ffmpeg(), "-hide_banner", "-i", str(video)], capture_output=True, text=True).stderr
        tags = re.findall(r"^\s+(\w+)\s+: (.*)$", header, flags=re.M)
        assert {name for name, _ in tags} <= {"major_brand", "minor_version", "compatible_brands", "encoder",
                                             "handler_name", "vendor_id"}, tags
        blob = video.read_bytes().lower()
        assert not any(secret.lower().encode() in blob for secret in SECRETS)
        assert "Audio: aac" in header  # the music is in
    # the texts are shown (that is not a secret), the method never
    assert "a person walks forward number 0" in text
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"""\b(src|href)\s*=""", text.split("<script")[0])  # nothing loaded but by the script


def test_refusals_of_make(made, tmp_path):
    root, args, _ = made
    runner = CliRunner()
    again = runner.invoke(cli, args)
    assert again.exit_code == 1 and "--overwrite" in again.output
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "mine.txt").write_text("not a study")
    refused = runner.invoke(cli, [*args[:-1], str(stranger), "--overwrite"])
    assert refused.exit_code == 1 and "not a study folder" in refused.output
    assert (stranger / "mine.txt").read_text() == "not a study"
    no_texts = runner.invoke(cli, ["study", "make", "--a", args[3], "--b", args[5], "--music", str(root / "music"),
                                   "--out", str(tmp_path / "x")])
    assert no_texts.exit_code == 1 and "--texts" in no_texts.output
    unknown = runner.invoke(cli, ["study", "make", "--a", args[3], "--b", args[5], "--questions", "speed",
                                  "--out", str(tmp_path / "y")])
    assert unknown.exit_code == 2 and "unknown question" in unknown.output
    disjoint = tmp_path / "other"
    disjoint.mkdir()
    np.save(disjoint / "zzz.npy", walking(FRAMES))
    none = runner.invoke(cli, ["study", "make", "--a", args[3], "--b", str(disjoint), "--questions", "quality",
                               "--out", str(tmp_path / "z")])
    assert none.exit_code == 1 and "no clip id is in both" in none.output
    assert not (tmp_path / "x").exists() and not (tmp_path / "z").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left behind


def test_overwrite_replaces_an_earlier_study(made, tmp_path):
    root, args, key = made
    copy = tmp_path / "study"
    shutil.copytree(root / "study", copy)
    out_index = args.index("--out") + 1
    rerun = [*args[:out_index], str(copy), "--overwrite", "--questions", "quality", "--catches", "0", "--repeats", "0",
             "--id", CLIPS[0]]
    run = CliRunner().invoke(cli, rerun)
    assert run.exit_code == 0, run.output
    new_key = json.loads((copy / "key.json").read_text())
    assert [t["kind"] for t in new_key["trials"]] == ["pair"]
    assert len(list((copy / "page" / "videos").iterdir())) == 2


# --------------------------------------------------------------------------- the page in a browser


def chromium_and_driver():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name) and shutil.which("chromedriver"):
            return shutil.which(name), shutil.which("chromedriver")
    return None


def start_browser(downloads: Path, profile: str):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    browser, driver = chromium_and_driver()
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--autoplay-policy=no-user-gesture-required", "--mute-audio", "--window-size=1000,900",
                 f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                              "download.prompt_for_download": False})
    session = webdriver.Chrome(service=Service(driver), options=options)
    session.set_script_timeout(30)
    session.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
    return session


def wait_for(condition, timeout=30.0, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


SCREEN_STATE = """
var v = document.getElementById('video'), boxes = Array.from(document.querySelectorAll('#questions input'));
var state = {src: v.getAttribute('src'), next_disabled: document.getElementById('next').disabled,
             prompt: document.getElementById('prompt').textContent,
             locked: v.ended ? null : boxes.length > 0 && boxes.every(function (b) { return b.disabled; })};
v.playbackRate = 4;
v.play();
return state;
"""
# Resolves when the video has played to its end (one round trip instead of polling).
UNTIL_ENDED = """
var done = arguments[arguments.length - 1], v = document.getElementById('video');
if (v.ended) { done([v.ended, v.videoWidth]); } else { v.addEventListener('ended', function () { done([v.ended, v.videoWidth]); }); }
"""
CHOOSE = """
arguments[0].forEach(function (pick) {
  document.querySelector('input[name="q-' + pick[0] + '"][value="' + pick[1] + '"]').click(); });
return document.getElementById('next').disabled;
"""


def answer_screen(session, key_by_file, chosen_roles):
    """One screen: locked until its video ends (checked when it has not ended already), played to the end,
    every question answered (radio clicks), then a real click on Next."""
    from selenium.webdriver.common.by import By

    state = session.execute_script(SCREEN_STATE)
    assert state["next_disabled"] and state["locked"] is not False  # a forced choice, opened by watching
    trial = key_by_file[state["src"]]
    assert session.execute_async_script(UNTIL_ENDED) == [True, VIDEO_WIDTH]
    video = next(v for v in trial["videos"] if v["file"] == state["src"])
    picks = [[question, "left" if video["left"] == role else "right"] for question, role in chosen_roles(trial).items()]
    assert session.execute_script(CHOOSE, picks) is False  # every question answered: Next opens
    session.find_element(By.ID, "next").click()
    return trial["trial"], state["prompt"], state["locked"]


@pytest.mark.slow
@pytest.mark.skipif(chromium_and_driver() is None, reason="no Chromium + chromedriver (Debian: chromium-driver)")
def test_page_in_a_real_browser(made, tmp_path):
    pytest.importorskip("selenium")
    from selenium.webdriver.common.by import By

    root, _, key = made
    page = root / "study" / "page" / "index.html"
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    key_by_file = {v["file"]: t for t in key["trials"] for v in t["videos"]}
    planted = {"beat": "a", "text": "b", "quality": "a"}

    def roles(trial):
        if trial["kind"] == "catch":
            return {q: "real" for q in planted}
        return planted

    with tempfile.TemporaryDirectory() as profile:
        session = start_browser(downloads, profile)
        try:
            session.get(page.resolve().as_uri())
            session.find_element(By.ID, "start").click()
            assert "rater code" in session.find_element(By.ID, "rater-error").text  # a code is required
            session.find_element(By.ID, "rater").send_keys("rater-7")
            session.find_element(By.ID, "start").click()
            seen = [answer_screen(session, key_by_file, roles) for _ in key["trials"]]
            session.find_element(By.ID, "download").click()
            saved = wait_for(lambda: [p for p in downloads.glob("*.json")], what="the downloaded answers")
            resources = session.execute_script(
                "return performance.getEntriesByType('resource').map(function (e) { return e.name; })")
        finally:
            session.quit()
    assert all(name.startswith(("file:", "blob:", "data:")) for name in resources), resources
    assert saved[0].name == f"answers-{key['study_id']}-rater-7.json"
    expected = [key["trials"][k]["trial"] for k, _ in rater_plan(key["study_id"], "rater-7", key["trials"])]
    assert [trial for trial, _, _ in seen] == expected  # the page's order is the Python twin's
    assert any(locked for _, _, locked in seen)
    texts = {t["trial"]: t["text"] for t in key["trials"]}
    assert [prompt for _, prompt, _ in seen] == [f"Text: {texts[t]}" for t in expected]
    answers = json.loads(saved[0].read_text())
    assert answers["rater"] == "rater-7" and all(r["watched"] > 0.9 for r in answers["trials"])
    result = score_study(root / "study" / "key.json", saved)
    assert result["per_rater"][0]["follows_plan"] and result["per_rater"][0]["included"]
    assert result["per_rater"][0]["consistency"] == 1.0
    wins = {row["question"]: (row["wins"], row["n"]) for row in result["per_question"]}
    assert wins == {"beat": (2, 2), "text": (0, 2), "quality": (2, 2)}
