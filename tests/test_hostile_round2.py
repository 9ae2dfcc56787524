"""Issue 21: hostile inputs, round 2 -- the commands added since round 1 keep the promises of docs/threat_model.md.

Each test builds the hostile file for real (a pickle that calls ``os.system``,
a FIFO, a ``/dev/zero`` link, a zip bomb, a long silent FLAC) and runs the
library call or the command on it; the ones about memory run in a subprocess
under ``RLIMIT_AS`` with a timeout.  The numbered comments refer to the items
of the issue.
"""

from __future__ import annotations

import os
import pickle
import signal
import zipfile

import numpy as np
import pytest

from motionkit import ParameterError

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX special files")


@pytest.fixture(autouse=True)
def _no_hang():
    """A reader that blocks (a FIFO opened without O_NONBLOCK) fails the test instead of hanging it."""

    def fail(*_):
        raise TimeoutError("reader blocked")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(240)  # above the subprocess cases' own timeouts
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


class _RunsCommand:
    """Pickles to a call of ``os.system(command)``: what a hostile GloVe file holds."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return os.system, (self.command,)


# --------------------------------------------------------------------------- 1. code execution


def _glove_folder(folder, *, words=None, index=None):
    folder.mkdir(exist_ok=True)
    np.save(folder / "our_vab_data.npy", np.arange(9, dtype=np.float32).reshape(3, 3))
    (folder / "our_vab_words.pkl").write_bytes(pickle.dumps(["sos", "eos", "unk"] if words is None else words))
    (folder / "our_vab_idx.pkl").write_bytes(pickle.dumps({"sos": 0, "eos": 1, "unk": 2} if index is None else index))
    return folder


def test_glove_pickles_are_read_without_running_code(tmp_path):
    from motionkit.t2m import load_word_vectors

    vectors = load_word_vectors(_glove_folder(tmp_path / "ok"))
    np.testing.assert_array_equal(vectors["eos"], [3.0, 4.0, 5.0])
    marker = tmp_path / "owned"
    for name in ("words", "index"):
        hostile = {name: [_RunsCommand(f"touch {marker}")]}
        folder = _glove_folder(tmp_path / name, **hostile)
        with pytest.raises(ParameterError, match=r"refused to load global (posix|os)\.system"):
            load_word_vectors(folder)
        assert not marker.exists()


@pytest.mark.parametrize("words, index, message", [
    ({"sos": 0}, None, r"words\.pkl: expected a list of words \(str\), got dict"),
    (["sos", 3], None, r"words\.pkl: expected a list of words"),
    (None, ["sos"], r"idx\.pkl: expected a dict word -> row, got list"),
    (None, {"sos": 0, "eos": 7, "unk": 2}, r"idx\.pkl: entry 'eos': 7 is not a row of the 3 vectors"),
    (None, {"sos": 0, "eos": True, "unk": 2}, r"idx\.pkl: entry 'eos': True is not a row"),
    (None, {"sos": 0, "unk": 2}, r"idx\.pkl has no row for 1 words .* \(first 'eos'\)"),
])
def test_glove_files_must_hold_a_word_list_and_a_word_index(tmp_path, words, index, message):
    from motionkit.t2m import load_word_vectors

    with pytest.raises(ParameterError, match=message):
        load_word_vectors(_glove_folder(tmp_path / "g", words=words, index=index))


def test_glove_special_files_are_refused_by_kind(tmp_path):
    from motionkit.t2m import load_word_vectors

    folder = _glove_folder(tmp_path / "g")
    (folder / "our_vab_words.pkl").unlink()
    os.mkfifo(folder / "our_vab_words.pkl")
    with pytest.raises(ParameterError, match=r"our_vab_words\.pkl: not a regular file \(a FIFO\)"):
        load_word_vectors(folder)
    (folder / "our_vab_data.npy").unlink()
    (folder / "our_vab_data.npy").symlink_to("/dev/zero")
    with pytest.raises(ParameterError, match=r"our_vab_data\.npy: not a regular file \(a character device\)"):
        load_word_vectors(folder)


# --------------------------------------------------------------------------- 2, 3, 11: convert humanml3d

BOMB_FRAMES = 400_000  # more than DEFAULT_MAX_FRAMES (360 000); 250 MB of float32 poses in 250 kB


def amass_zip_bomb(path, frames=BOMB_FRAMES):
    """An AMASS-layout .npz whose poses / trans inflate to ``frames`` rows of zeros (kilobytes on disk)."""
    from numpy.lib import format as npy_format

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, width in (("poses", 156), ("trans", 3)):
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                npy_format.write_array_header_1_0(member, {"descr": "<f4", "fortran_order": False,
                                                           "shape": (frames, width)})
                block = bytes(width * 4 * 10_000)
                for _ in range(frames // 10_000):
                    member.write(block)
        for name, value in (("betas", np.zeros(16)), ("gender", np.array("male")),
                            ("mocap_framerate", np.array(120.0))):
            with archive.open(f"{name}.npy", "w") as member:
                np.lib.format.write_array(member, value)
    return path


@pytest.fixture(scope="module")
def bomb(tmp_path_factory):
    return amass_zip_bomb(tmp_path_factory.mktemp("bomb") / "bomb_poses.npz")


def _humanml3d_args(inputs, out, index):
    return ["motionkit", "convert", "humanml3d", out, "--amass", inputs / "amass", "--index", index,
            "--texts", inputs / "texts", "--body-models", inputs / "body_models", "--no-mirror", "-j", "1", "-q",
            "--allow-empty-split"]  # no --splits on purpose: the hostile files are the point


def test_convert_humanml3d_hostile_index_sources_and_captions(test_data_dir, tmp_path, bomb):
    import csv
    import shutil

    from cli_cases import one_line_error, run_cases

    inputs = tmp_path / "inputs"
    shutil.copytree(test_data_dir / "humanml3d_build" / "inputs", inputs)
    subject = inputs / "amass" / "CMU" / "01"
    os.mkfifo(subject / "fifo_poses.npz")
    (subject / "zero_poses.npz").symlink_to("/dev/zero")
    (subject / "folder_poses.npz").mkdir()
    (subject / "random_poses.npz").write_bytes(np.random.default_rng(0).bytes(5000))
    shutil.copy(bomb, subject / "bomb_poses.npz")
    rows = [line for line in (inputs / "index.csv").read_text().splitlines() if "humanact12" not in line]
    for kind in ("fifo", "zero", "folder", "random", "bomb"):
        rows.append(f"./pose_data/CMU/01/{kind}_poses.npy,0,20,h_{kind}.npy")
        (inputs / "texts" / f"h_{kind}.txt").write_text("a person waits#a/DET person/NOUN wait/VERB#0.0#0.0\n")
    index = inputs / "index.csv"
    index.write_bytes(b"\xef\xbb\xbf" + "\n".join(rows).encode() + b"\n")  # a spreadsheet's BOM (#11)
    captions = tmp_path / "elsewhere.txt"
    shutil.move(inputs / "texts" / "000005.txt", captions)
    (inputs / "texts" / "000005.txt").symlink_to(captions)  # a linked caption file is read (#11)
    (tmp_path / "zero.csv").symlink_to("/dev/zero")
    os.mkfifo(tmp_path / "fifo.csv")
    out = tmp_path / "out"

    zero, fifo, run = run_cases([_humanml3d_args(inputs, tmp_path / "o1", tmp_path / "zero.csv"),
                                 _humanml3d_args(inputs, tmp_path / "o2", tmp_path / "fifo.csv"),
                                 _humanml3d_args(inputs, out, index)], timeout=120)

    assert one_line_error(zero).endswith("zero.csv: not a regular file (a character device); refused")  # 2
    assert one_line_error(fifo).endswith("fifo.csv: not a regular file (a FIFO); refused")  # 2
    assert run["status"] == 1 and "Traceback" not in run["stderr"], run["stderr"]
    with open(out / "errors.csv", newline="") as handle:
        errors = {row["id"]: row["error"] for row in csv.DictReader(handle)}
    assert errors.keys() == {"h_fifo", "h_zero", "h_folder", "h_random", "h_bomb"}
    assert errors["h_fifo"].endswith("fifo_poses.npz: not a regular file (a FIFO); refused")  # 11
    assert errors["h_zero"].endswith("zero_poses.npz: not a regular file (a character device); refused")
    assert errors["h_folder"].endswith("folder_poses.npz: not a regular file (a folder); refused")
    assert errors["h_random"] == "CMU/01/random_poses.npz: not a valid .npz archive (File is not a zip file)"
    assert errors["h_bomb"].startswith(f"CMU/01/bomb_poses.npz[poses]: claims {BOMB_FRAMES} frames, more than")  # 3
    assert (out / "new_joint_vecs" / "000005.npy").is_file()  # its caption file is a link
    assert run["peak_mb"] < 1000, run["peak_mb"]  # the bomb's 250 MB of poses were never inflated


def test_index_csv_names_that_cannot_be_file_names_are_refused(tmp_path):
    from motionkit import MotionkitError
    from motionkit.convert.humanml3d import read_index_csv

    index = tmp_path / "index.csv"
    index.write_text("source_path,start_frame,end_frame,new_name\nx.npy,0,1," + "a" * 300 + ".npy\n")
    with pytest.raises(MotionkitError, match=r"line 2: new_name of 300 characters is too long \(at most 200 bytes"):
        read_index_csv(index)
    index.write_text("source_path,start_frame,end_frame,new_name\nx.npy,0,1,\"" + "a" * 200_000 + "\"\n")
    with pytest.raises(MotionkitError, match=r"line \d+: not a readable CSV row \(field larger than field limit"):
        read_index_csv(index)
    index.write_bytes(b"source_path,start_frame,end_frame,new_name\nx.npy,0,1,caf\xe9\n")
    with pytest.raises(MotionkitError, match=r"index\.csv: not UTF-8 text \(byte 56: invalid continuation"):
        read_index_csv(index)


# --------------------------------------------------------------------------- 3, 9, 10, 11: export / fit


def test_export_and_fit_hostile_parameter_files(tmp_path, bomb):
    from cli_cases import one_line_error, run_cases

    from motionkit.synthetic import walking

    def params(name, frames=5, value=0.0, **extra):
        np.savez(tmp_path / name, smpl_poses=np.full((frames, 72), value), smpl_trans=np.zeros((frames, 3)), **extra)
        return tmp_path / name

    np.save(tmp_path / "walk.npy", walking(30))
    os.mkfifo(tmp_path / "fifo.npz")
    (tmp_path / "devzero.npz").symlink_to("/dev/zero")
    cases = {
        "bomb": ["export", "bvh", bomb, tmp_path / "bomb.bvh"],  # 3
        "zero_frames_bvh": ["export", "bvh", params("zero.npz", frames=0), tmp_path / "zero.bvh"],  # 9
        "zero_frames_mesh": ["export", "mesh", tmp_path / "zero.npz", tmp_path / "zero.glb"],
        "huge_mesh": ["export", "mesh", params("huge.npz", value=1e30), tmp_path / "huge.glb"],  # 10
        "fps_zero": ["export", "bvh", params("fps0.npz", fps=np.array([0.0])), tmp_path / "fps0.bvh"],
        "fps_unknown": ["export", "bvh", params("fpsnan.npz", fps=np.array([np.nan])), tmp_path / "nan.bvh"],
        "fifo": ["export", "bvh", tmp_path / "fifo.npz", tmp_path / "fifo.bvh"],  # 11
        "dev_zero": ["export", "mesh", tmp_path / "devzero.npz", tmp_path / "devzero.glb"],
        "smoothness_inf": ["fit", "smpl", tmp_path / "walk.npy", tmp_path / "inf.npz", "--smoothness", "inf"],  # 9
        "smoothness_nan": ["fit", "smpl", tmp_path / "walk.npy", tmp_path / "nan.npz", "--smoothness", "nan"],
        "fps_nan_option": ["export", "bvh", tmp_path / "walk.npy", tmp_path / "w.bvh", "--fps", "nan"],
    }
    results = dict(zip(cases, run_cases([["motionkit", *case] for case in cases.values()], timeout=120)))

    assert f"bomb_poses.npz[poses]: claims {BOMB_FRAMES} frames, more than the limit" in one_line_error(results["bomb"])
    assert results["bomb"]["peak_mb"] < 1000 and not (tmp_path / "bomb.bvh").exists()
    assert one_line_error(results["zero_frames_bvh"]).endswith("zero.npz: no frames (poses (0, 72))")
    assert one_line_error(results["zero_frames_mesh"]).endswith("zero.npz: no frames (poses (0, 72))")
    assert "poses have components up to 1e+30; expected axis-angle rotations" in one_line_error(results["huge_mesh"])
    assert one_line_error(results["fps_zero"]).endswith("fps0.npz: fps is 0; a frame rate must be a positive number")
    assert results["fps_unknown"]["status"] == 0
    assert "fpsnan.npz: no frame rate recorded; using 20 FPS (set --fps)" in results["fps_unknown"]["stderr"]
    assert one_line_error(results["fifo"]).endswith("fifo.npz: not a regular file (a FIFO); refused")
    assert one_line_error(results["dev_zero"]).endswith("devzero.npz: not a regular file (a character device); refused")
    for name, value in (("smoothness_inf", "inf"), ("smoothness_nan", "nan"), ("fps_nan_option", "nan")):
        assert results[name]["status"] == 2 and f"'{value}' is not a finite number" in results[name]["stderr"]
    assert not any((tmp_path / name).exists() for name in ("zero.bvh", "zero.glb", "huge.glb", "fps0.bvh"))


# --------------------------------------------------------------------------- 2, 4, 9, 10, 11: render / plot


def _silent_flac(path, seconds):
    """``seconds`` of 8-kHz silence as FLAC: kilobytes on disk, ~176 kB per second of float32 at 44.1 kHz decoded."""
    import subprocess

    from motionkit.viz.video import ffmpeg_exe

    subprocess.run([ffmpeg_exe(), "-nostdin", "-loglevel", "error", "-f", "lavfi", "-i", "anullsrc=r=8000:cl=mono",
                    "-t", str(seconds), "-c:a", "flac", "-y", str(path)], check=True)
    return path


def test_render_and_plot_hostile_inputs(tmp_path):
    from cli_cases import one_line_error, run_cases

    from motionkit.synthetic import walking
    from motionkit.viz.video import AUDIO_RATE, decode_audio

    walk = tmp_path / "walk.npy"
    np.save(walk, walking(30)[:30])
    np.save(tmp_path / "huge.npy", np.full((30, 22, 3), 1e30))
    np.save(tmp_path / "empty.npy", np.zeros((0, 22, 3)))
    np.save(tmp_path / "flat.npy", np.zeros((30, 17, 2)))
    np.save(tmp_path / "nan263.npy", np.full((10, 263), np.nan, np.float32))
    os.mkfifo(tmp_path / "fifo.pkl")
    os.mkfifo(tmp_path / "fifo.wav")
    (tmp_path / "zero.pkl").symlink_to("/dev/zero")
    (tmp_path / "zero.wav").symlink_to("/dev/zero")
    flac = _silent_flac(tmp_path / "long.flac", 1200)  # 20 min: 212 MB of samples at 44.1 kHz if decoded whole
    render = ["motionkit", "render", walk, "--size", "64", "-o"]
    cases = {
        "long_music": [*render, tmp_path / "music.mp4", "--music", flac, "--music-offset", "600"],  # 4
        "overlay_fifo": [*render, tmp_path / "a.mp4", "--overlay", tmp_path / "fifo.pkl"],  # 2
        "overlay_zero": [*render, tmp_path / "b.mp4", "--overlay", tmp_path / "zero.pkl"],
        "overlay_2d": [*render, tmp_path / "c.mp4", "--overlay", tmp_path / "flat.npy"],  # 9
        "music_fifo": [*render, tmp_path / "d.mp4", "--music", tmp_path / "fifo.wav"],  # 11
        "music_zero": [*render, tmp_path / "e.mp4", "--music", tmp_path / "zero.wav"],
        "huge": ["motionkit", "render", tmp_path / "huge.npy", "-o", tmp_path / "f.mp4"],  # 9
        "empty": ["motionkit", "render", tmp_path / "empty.npy", "-o", tmp_path / "g.mp4"],
        "fps_zero": [*render, tmp_path / "h.mp4", "--fps", "0"],
        "offset_nan": [*render, tmp_path / "i.mp4", "--music", flac, "--music-offset", "nan"],
        "plot_nan": ["motionkit", "plot", "features", tmp_path / "nan263.npy", "-o", tmp_path / "p.png"],  # 10
    }
    results = dict(zip(cases, run_cases(list(cases.values()), timeout=120)))

    assert results["long_music"]["status"] == 0, results["long_music"]["stderr"]
    # Decoded whole, then cut: ~520 MB for this track (2.5 GB for the 2 h); the span: ~100 MB.
    assert results["long_music"]["peak_mb"] < 300, results["long_music"]["peak_mb"]
    audio = decode_audio(tmp_path / "music.mp4")
    assert abs(audio.shape[0] / AUDIO_RATE - 30 / 20) < 0.05 and np.abs(audio).max() < 1e-3
    assert one_line_error(results["overlay_fifo"]).endswith("fifo.pkl: not a regular file (a FIFO); refused")
    assert one_line_error(results["overlay_zero"]).endswith("zero.pkl: not a regular file (a character device); refused")
    assert one_line_error(results["overlay_2d"]).endswith("flat.npy: overlay points must have shape (T, K, 3), "
                                                          "got (30, 17, 2)")
    assert one_line_error(results["music_fifo"]).endswith("fifo.wav: not a regular file (a FIFO); refused")
    assert one_line_error(results["music_zero"]).endswith("zero.wav: not a regular file (a character device); refused")
    assert "huge.npy has coordinates up to 1e+30; expected joint positions in metres" in one_line_error(results["huge"])
    assert one_line_error(results["empty"]).endswith("empty.npy: a motion to draw needs at least 2 frames, "
                                                     "got shape (0, 22, 3)")
    assert results["fps_zero"]["status"] == 2 and "'0' is not > 0" in results["fps_zero"]["stderr"]
    assert results["offset_nan"]["status"] == 2 and "'nan' is not a finite number" in results["offset_nan"]["stderr"]
    assert "nan263.npy contains NaN or inf values (2630 entries" in one_line_error(results["plot_nan"])
    assert not (tmp_path / "p.png").exists()


def test_audio_is_decoded_up_to_the_limit_only(tmp_path, monkeypatch):
    from scipy.io import wavfile

    from motionkit.audio.files import load_audio
    from motionkit.viz.video import decode_audio

    wavfile.write(str(tmp_path / "ten.wav"), 8000, np.zeros(80_000, np.float32))
    signal, rate = load_audio(tmp_path / "ten.wav")
    assert rate == 8000 and signal.shape == (80_000,)
    monkeypatch.setenv("MOTIONKIT_MAX_AUDIO_SECONDS", "5")
    for read in (load_audio, decode_audio):
        with pytest.raises(ParameterError, match=r"ten\.wav: more than 5 s of audio \(raise the limit"):
            read(tmp_path / "ten.wav")
    assert decode_audio(tmp_path / "ten.wav", offset=8.0, duration=1.0).shape == (44_100,)  # a span is fine
    with pytest.raises(ParameterError, match=r"audio file not found: .*missing\.wav"):
        load_audio(tmp_path / "missing.wav")


# --------------------------------------------------------------------------- 6: ConvertedFolder


def _converted_folder(root):
    """The smallest folder ConvertedFolder opens: Mean/Std, a split list, one clip with joints and text."""
    for name in ("new_joint_vecs", "new_joints", "texts"):
        (root / name).mkdir(parents=True)
    np.save(root / "Mean.npy", np.zeros(263, np.float32))
    np.save(root / "Std.npy", np.ones(263, np.float32))
    (root / "train.txt").write_text("a\n")
    np.save(root / "new_joint_vecs" / "a.npy", np.zeros((30, 263), np.float32))
    np.save(root / "new_joints" / "a.npy", np.zeros((30, 22, 3), np.float32))
    (root / "texts" / "a.txt").write_text("a person waits#a/DET person/NOUN wait/VERB#0.0#0.0\n")
    (root / "manifest.json").write_text('{"fps": 20}')
    return root


def _replace(path, make):
    if path.is_dir() and not path.is_symlink():
        path.rmdir()
    elif os.path.lexists(path):
        path.unlink()
    make(path)


FOLDER_CASES = {
    "Mean.npy fifo": ("Mean.npy", os.mkfifo, r"Mean\.npy: not a regular file \(a FIFO\)"),
    "Mean.npy /dev/zero": ("Mean.npy", lambda p: p.symlink_to("/dev/zero"), r"\(a character device\)"),
    "Mean.npy object": ("Mean.npy", lambda p: np.save(p, np.array([None] * 263), allow_pickle=True),
                        r"Mean\.npy: holds dtype '\|O'"),
    "Std.npy folder": ("Std.npy", lambda p: p.mkdir(), r"Std\.npy: not a regular file \(a folder\)"),
    "manifest latin-1": ("manifest.json", lambda p: p.write_bytes(b'{"name": "caf\xe9"}'),
                         r"manifest\.json: not UTF-8 text \(byte 13"),
    "manifest fps text": ("manifest.json", lambda p: p.write_text('{"fps": "60"}'),
                          r"manifest\.json: \"fps\" must be a positive number, got '60'"),
    "manifest fps NaN": ("manifest.json", lambda p: p.write_text('{"fps": NaN}'),
                         r"manifest\.json: \"fps\" must be a positive number, got nan"),
    "manifest list": ("manifest.json", lambda p: p.write_text("[20]"), r"expected a JSON object, got list"),
}


@pytest.mark.parametrize("case", list(FOLDER_CASES))
def test_converted_folder_opening_errors_are_parameter_errors(tmp_path, case):
    from motionkit.data import ConvertedFolder

    name, make, message = FOLDER_CASES[case]
    root = _converted_folder(tmp_path / "data")
    _replace(root / name, make)
    with pytest.raises(ParameterError, match=message):
        ConvertedFolder(root)


def test_converted_folder_reads_are_parameter_errors(tmp_path):
    from numpy.lib import format as npy_format

    from motionkit.data import ConvertedFolder

    root = _converted_folder(tmp_path / "data")
    folder = ConvertedFolder(root)
    assert folder.split_ids("train") == ["a"] and folder.load_joints("a").shape == (30, 22, 3)
    (root / "val.txt").write_bytes(b"caf\xe9\n")
    with pytest.raises(ParameterError, match=r"val\.txt: not UTF-8 text"):
        folder.split_ids("val")
    (root / "texts" / "a.txt").write_bytes(b"caf\xe9#x#0#0\n")
    with pytest.raises(ParameterError, match=r"a\.txt: not UTF-8 text"):
        folder.load_captions("a")
    _replace(root / "texts" / "a.txt", os.mkfifo)
    with pytest.raises(ParameterError, match=r"a\.txt: not a regular file \(a FIFO\)"):
        folder.load_captions("a")
    with open(root / "new_joints" / "a.npy", "wb") as handle:  # claims 24.6 GiB, holds nothing
        npy_format.write_array_header_1_0(handle, {"descr": "<f4", "fortran_order": False,
                                                   "shape": (100_000_000, 22, 3)})
    with pytest.raises(ParameterError, match=r"a\.npy: header claims shape \(100000000, 22, 3\)"):
        folder.load_joints("a")
    np.save(root / "new_joints" / "a.npy", np.full((30, 22, 3), np.nan, np.float32))
    with pytest.raises(ParameterError, match=r"a\.npy contains NaN or inf values"):
        folder.load_joints("a")
    _replace(root / "new_joint_vecs" / "a.npy", os.mkfifo)
    with pytest.raises(ParameterError, match=r"a\.npy: not a regular file \(a FIFO\)"):
        folder.load_features("a")


# --------------------------------------------------------------------------- 8, 10: features mirror


def test_features_mirror_stays_in_out_and_refuses_bad_files(tmp_path):
    from click.testing import CliRunner

    from motionkit.synthetic import walking
    from motionkit_cli.main import cli

    source, out = tmp_path / "in", tmp_path / "deep" / "out"
    source.mkdir()
    out.mkdir(parents=True)
    np.save(source / "a.npy", walking(20))
    np.save(source / "nan.npy", np.full((20, 22, 3), np.nan))
    np.save(source / "huge.npy", np.full((20, 22, 3), 1e30))
    np.save(source / "empty.npy", np.zeros((0, 22, 3)))
    np.save(source / "one263.npy", np.zeros((1, 263), np.float32))
    os.mkfifo(source / "fifo.npy")
    (source / "zero.txt").symlink_to("/dev/zero")
    before = sorted(p.name for p in tmp_path.iterdir())
    escape = CliRunner().invoke(cli, ["features", "mirror", str(source), str(out), "--prefix", "../../"])
    assert escape.exit_code == 2 and "'../../' must be a plain file-name prefix" in escape.output  # 8
    assert sorted(p.name for p in tmp_path.iterdir()) == before and not any(out.iterdir())

    result = CliRunner().invoke(cli, ["features", "mirror", str(source), str(out)])
    assert result.exit_code == 1 and "1 mirrored, 0 already done, 6 failed" in result.output  # 10
    lines = {line.split(":", 1)[0].strip(): line for line in result.output.splitlines()[1:]}
    assert "joints contains NaN or inf values" in lines["nan.npy"]
    assert "joints has coordinates up to 1e+30" in lines["huge.npy"]
    assert "joints must have at least 1 frames" in lines["empty.npy"]
    assert "features need at least 2 frames to mirror, got 1" in lines["one263.npy"]
    assert "fifo.npy: not a regular file (a FIFO)" in lines["fifo.npy"]
    assert "zero.txt: not a regular file (a character device)" in lines["zero.txt"]
    assert sorted(p.name for p in out.iterdir()) == ["Ma.npy"]


# --------------------------------------------------------------------------- 2, 7, 9, 10: mcm

MCM_CONFIG = dict(name="hostile", text_encoder="hashing", hashing_dim=16, max_frames=24, min_frames=16, latent_dim=16,
                  ff_size=16, num_layers=1, num_heads=2, text_latent_dim=16, text_ff_size=16, text_num_layers=1,
                  text_num_heads=2, batch_size_text=4, batch_size_control=4, ddim_steps=2, log_every=1, save_every=0)


@pytest.fixture(scope="module")
def mcm_run(tmp_path_factory):
    pytest.importorskip("torch")
    import json

    import mcm
    from mcm.synthetic import make_folder

    root = tmp_path_factory.mktemp("mcm")
    data = make_folder(root / "data", n_clips=4, n_frames=30, seed=0)
    config = root / "small.json"
    config.write_text(json.dumps(MCM_CONFIG))
    result = mcm.train(data, stage="text", out=root / "ck.pt", config=mcm.load_config(config), steps=2)
    return {"root": root, "data": data, "config": config, "checkpoint": result.checkpoint}


def _forged_checkpoints(mcm_run, folder):
    """A checkpoint whose weights are of another config, and one whose training state is a string."""
    import torch

    payload = torch.load(mcm_run["checkpoint"], weights_only=True)
    other = dict(payload, config=dict(payload["config"], latent_dim=32))
    torch.save(other, folder / "other_config.pt")
    torch.save(dict(payload, training_state={"optimizer": "x", "step": 1, "seed": 0}), folder / "bad_state.pt")
    return folder / "other_config.pt", folder / "bad_state.pt"


def test_mcm_commands_refuse_hostile_inputs_and_overwrites(mcm_run, tmp_path):
    import json

    from cli_cases import one_line_error, run_cases

    data, config, checkpoint = mcm_run["data"], mcm_run["config"], mcm_run["checkpoint"]
    other_config, bad_state = _forged_checkpoints(mcm_run, tmp_path)
    victim = tmp_path / "victim.pt"
    victim.write_bytes(b"the user's file")
    (tmp_path / "link.pt").symlink_to(victim)
    samples = tmp_path / "samples"
    samples.mkdir()
    (samples / "samples.json").write_text("the user's notes")
    (tmp_path / "negative.json").write_text(json.dumps(dict(MCM_CONFIG, max_frames=-5)))
    (tmp_path / "huge.json").write_text(json.dumps(dict(MCM_CONFIG, latent_dim=65536, ff_size=65536, num_layers=8)))
    os.mkfifo(tmp_path / "fifo.npy")
    os.mkfifo(tmp_path / "fifo.json")
    sparse = {}
    for name in ("manifest.json", "train.txt"):  # 3 GB of NULs, no disk used (#6: MemoryError before)
        folder = _converted_folder(tmp_path / f"sparse_{name}")
        _replace(folder / name, lambda p: p.write_bytes(b""))
        with open(folder / name, "r+b") as handle:
            handle.truncate(3 << 30)
        sparse[name] = ["mcm", "train", "--data", folder, "--stage", "text", "--config", config, "--steps", "1",
                        "--out", tmp_path / f"{name}.pt"]
    train = ["mcm", "train", "--data", data, "--stage", "text", "--config", config, "--steps", "2"]
    sample = ["mcm", "sample", "--checkpoint", checkpoint, "--text", "a person walks", "--frames", "8"]
    cases = {
        "train_over_file": [*train, "--out", victim],  # 7
        "train_through_link": [*train, "--out", tmp_path / "link.pt", "--overwrite"],
        "sample_over_listing": [*sample, "--out", samples],
        "batch_size_zero": [*train, "--out", tmp_path / "a.pt", "--batch-size", "0"],  # 10
        "sample_steps_zero": [*sample, "--out", tmp_path / "s1", "--steps", "0"],
        "num_samples_zero": [*sample, "--out", tmp_path / "s2", "--num-samples", "0"],
        "steps_negative": [*train, "--out", tmp_path / "b.pt", "--steps", "-3"],  # 9
        "frames_huge": [*sample, "--out", tmp_path / "s3", "--frames", "100000000"],
        "other_config": ["mcm", "sample", "--checkpoint", other_config, "--text", "x", "--out", tmp_path / "s4"],
        "negative_max_frames": [*train[:-4], "--config", tmp_path / "negative.json", "--out", tmp_path / "c.pt"],
        "huge_config": [*train[:-4], "--config", tmp_path / "huge.json", "--out", tmp_path / "d.pt"],
        "bad_training_state": [*train, "--resume", bad_state, "--out", tmp_path / "e.pt"],
        "audio_fifo": [*sample, "--out", tmp_path / "s5", "--audio", tmp_path / "fifo.npy"],  # 2
        "config_fifo": [*train[:-4], "--config", tmp_path / "fifo.json", "--out", tmp_path / "f.pt"],
        "checkpoint_fifo": ["mcm", "sample", "--checkpoint", tmp_path / "fifo.npy", "--text", "x", "--out",
                            tmp_path / "s6"],
        "sparse_manifest": sparse["manifest.json"],  # 6
        "sparse_split": sparse["train.txt"],
        "full_disk": [*train, "--out", tmp_path / "full.pt"],  # 9: every write past 64 kB fails as on a full disk
    }
    results = dict(zip(cases, run_cases(list(cases.values()), timeout=120, file_size_limit=64 << 10)))

    assert one_line_error(results["train_over_file"]).endswith("victim.pt exists (use --overwrite to replace it)")
    assert one_line_error(results["train_through_link"]).endswith("link.pt is a symbolic link; refusing to write "
                                                                  "through it")
    assert victim.read_bytes() == b"the user's file"
    assert one_line_error(results["sample_over_listing"]).endswith("samples.json exists (use --overwrite to replace it)")
    assert (samples / "samples.json").read_text() == "the user's notes" and len(list(samples.iterdir())) == 1
    for name in ("batch_size_zero", "sample_steps_zero", "num_samples_zero", "steps_negative"):
        assert results[name]["status"] == 2 and "is not in the range" in results[name]["stderr"], name
    assert results["frames_huge"]["status"] == 2 and "more than the frame limit 360000" in results["frames_huge"]["stderr"]
    assert "checkpoint weights do not fit its config (Error(s) in loading state_dict" in one_line_error(
        results["other_config"])
    assert "max_frames must be an integer >= 1, got -5" in one_line_error(results["negative_max_frames"])
    assert "more than the limit of 1000000000 (raise it with MCM_MAX_PARAMETERS)" in one_line_error(
        results["huge_config"])
    assert "is not a valid MCM checkpoint: training_state is not a dict with an optimizer state" in one_line_error(
        results["bad_training_state"])
    assert one_line_error(results["audio_fifo"]).endswith("fifo.npy: not a regular file (a FIFO); refused")
    assert one_line_error(results["config_fifo"]).endswith("fifo.json: not a regular file (a FIFO); refused")
    assert one_line_error(results["checkpoint_fifo"]).endswith("fifo.npy: not a regular file (a FIFO); refused")
    assert one_line_error(results["sparse_manifest"]).endswith(
        f"manifest.json: {3 << 30} bytes, more than the limit of {64 << 20} (raise it with max_bytes= or "
        "MOTIONKIT_MAX_TEXT_BYTES)")
    assert f"train.txt: {3 << 30} bytes, more than the limit" in one_line_error(results["sparse_split"])
    assert max(result["peak_mb"] for result in results.values()) < 2000
    full = results["full_disk"]  # the checkpoint (~1 MB) fails; the step lines before it are fine
    assert full["status"] == 1 and "Traceback" not in full["stderr"], full["stderr"]
    assert full["stderr"].splitlines()[-1] == f"Error: cannot write {tmp_path / 'full.pt'}: File too large"
    assert not (tmp_path / "full.pt").exists() and not list(tmp_path.glob(".full.pt.*"))  # no partial file


# --------------------------------------------------------------------------- 7, 10: eval --out


def test_eval_out_follows_the_overwrite_rule_and_writes_every_format(tmp_path):
    import json

    from click.testing import CliRunner

    from motionkit.synthetic import walking
    from motionkit_cli.main import cli

    pred = tmp_path / "pred"
    pred.mkdir()
    for seed in range(3):
        motion = walking(60)
        np.save(pred / f"clip{seed}.npy", motion + 0.01 * seed)
    common = ["eval", "--pred", str(pred), "--gt", str(pred), "--fps", "60", "--metric", "fid_k"]
    victim = tmp_path / "victim.html"
    victim.write_text("the user's page")
    refused = CliRunner().invoke(cli, [*common, "--format", "html", "--out", str(victim)])
    assert refused.exit_code == 1 and "victim.html exists (use --overwrite to replace it)" in refused.output  # 7
    assert victim.read_text() == "the user's page"
    table = tmp_path / "t.txt"
    result = CliRunner().invoke(cli, [*common, "--format", "table", "--out", str(table)])
    assert result.exit_code == 0 and "fid_k" in table.read_text()  # 10: it wrote nothing before
    result = CliRunner().invoke(cli, [*common, "--format", "json", "--out", str(table), "--overwrite"])
    assert result.exit_code == 0 and json.loads(table.read_text())["summary"]["fid_k"] == pytest.approx(0, abs=1e-6)


# --------------------------------------------------------------------------- 2, 11: the converters' other text files


def test_converter_text_files_are_regular_bounded_and_bom_tolerant(tmp_path):
    from motionkit.convert.beat2 import _read_split_csv
    from motionkit.convert.textgrid import read_textgrid

    split = tmp_path / "train_test_split.csv"
    split.write_bytes(b"\xef\xbb\xbfid,type\r\n2_scott_0_1_1,train\r\n")  # Excel's CSV: the id column was lost
    assert _read_split_csv(split) == {"2_scott_0_1_1": "train"}
    os.mkfifo(tmp_path / "a.TextGrid")
    with pytest.raises(ParameterError, match=r"a\.TextGrid: not a regular file \(a FIFO\)"):
        read_textgrid(tmp_path / "a.TextGrid")
    with open(tmp_path / "big.TextGrid", "wb") as handle:
        handle.truncate(1 << 30)
    with pytest.raises(ParameterError, match=r"big\.TextGrid: 1073741824 bytes, more than the limit of 67108864"):
        read_textgrid(tmp_path / "big.TextGrid")
