"""File-level fuzzing of `motionkit convert aist++` and `motionkit eval` (issue 10), black-box.

A corpus made by ``motionkit demo`` is mutated (truncated, bit-flipped, wrong
keys, forged pickles, huge length claims, special files, links) and run
through the command line in a subprocess under an address-space limit
(``RLIMIT_AS``).  Asserted: exit status 1, one line per bad file naming it, no
traceback, the good clips converted exactly as from the clean corpus, and
nothing outside OUT touched (a sibling folder and the corpus hash the same
before and after).  Only files and the CLI are used, so the test does not
depend on how the converter runner is organised.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import resource
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npy_format

import hostile_pickles as forged

pytestmark = [pytest.mark.slow, pytest.mark.skipif(sys.platform == "win32", reason="POSIX special files")]

MEMORY_LIMIT = 3 << 30  # bytes of address space for each command
GOOD = "gBR_sBM_cAll_d01_mBR0_ch01"
MOTIONKIT = [sys.executable, "-c", "from motionkit_cli.main import main; main()"]


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_motionkit(*args, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.run(
        [*MOTIONKIT, *map(str, args)], capture_output=True, text=True, timeout=timeout, preexec_fn=_limit_memory,
        env=env,
    )


def tree_hashes(root: Path) -> dict:
    """Path -> content hash (or link target / kind) of everything under ``root``, links not followed."""
    hashes = {}
    for path in sorted(root.rglob("*")):
        relative = str(path.relative_to(root))
        if path.is_symlink():
            hashes[relative] = "link:" + os.readlink(path)
        elif path.is_file():
            hashes[relative] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            hashes[relative] = "dir" if path.is_dir() else "special"
    return hashes


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    work = tmp_path_factory.mktemp("demo")
    result = run_motionkit("demo", "--workdir", work, "-n", 3, "-j", 1)
    assert result.returncode == 0, result.stderr
    return work


def bit_flipped(data: bytes, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    flipped = bytearray(data)
    for position in rng.choice(len(data), 6, replace=False):
        flipped[position] ^= 1 << int(rng.integers(8))
    return bytes(flipped)


def huge_length_claim() -> bytes:
    """A pickle whose BINBYTES8 opcode claims 2^40 bytes (a plain file read(n) would allocate them)."""
    return b"\x80\x04" + pickle.BINBYTES8 + (1 << 40).to_bytes(8, "little") + b"abc"


def mutated_motions(good: bytes) -> dict:
    """Mutation name -> pickle bytes; every one must fail."""
    return {
        "truncated": good[: len(good) // 2],
        "empty": b"",
        "wrong_keys": pickle.dumps({"poses": np.zeros((5, 72)), "trans": np.zeros((5, 3))}, protocol=2),
        "not_a_dict": pickle.dumps([1, 2, 3], protocol=2),
        "object_dtype_from_bytes": forged.object_array_from_raw_bytes(),
        "zero_itemsize_bomb": forged.zero_itemsize_bomb(),
        "bytearray_bomb": forged.huge_bytearray(),
        "ndarray_newobj_bomb": forged.huge_ndarray_newobj(),
        "huge_length_claim": huge_length_claim(),
        "nan_poses": pickle.dumps({"smpl_poses": np.full((30, 72), np.nan), "smpl_trans": np.zeros((30, 3)),
                                   "smpl_scaling": np.ones(1)}, protocol=2),
    }


def build_corpus(demo: Path, root: Path) -> tuple[Path, dict]:
    """The demo corpus plus mutated clips (ch10, ch11, ... of the mBR0 music); returns (corpus, id -> kind)."""
    corpus = root / "corpus"
    shutil.copytree(demo / "aist", corpus, symlinks=True)
    motions = corpus / "motions"
    good = (motions / f"{GOOD}.pkl").read_bytes()
    expected = {}

    def clip(index: int, kind: str) -> Path:
        seq_id = f"gBR_sBM_cAll_d01_mBR0_ch{10 + index:02d}"
        expected[seq_id] = kind
        return motions / f"{seq_id}.pkl"

    index = 0
    for index, (kind, payload) in enumerate(mutated_motions(good).items()):
        clip(index, kind).write_bytes(payload)
    special = {
        "dev_zero_link": lambda p: p.symlink_to("/dev/zero"),
        "fifo": lambda p: os.mkfifo(p),
        "folder": lambda p: p.mkdir(),
        "link_loop": lambda p: p.symlink_to(p.name),
        "dangling_link": lambda p: p.symlink_to(root / "nowhere.pkl"),
    }
    for offset, (kind, make) in enumerate(special.items(), start=index + 1):
        make(clip(offset, kind))
    # Bit flips may leave a valid pickle: those clips may convert or fail, never crash.
    for seed in range(4):
        clip(40 + seed, "bit_flipped").write_bytes(bit_flipped(good, seed))
    # A link to a good pickle outside the corpus is an ordinary input.
    outside = root / "elsewhere" / "copy.pkl"
    outside.parent.mkdir()
    outside.write_bytes(good)
    clip(50, "good_link").symlink_to(outside)
    return corpus, expected


def test_mutated_corpus_fails_file_by_file_and_converts_the_good_clips(demo, tmp_path):
    corpus, expected = build_corpus(demo, tmp_path)
    sibling = tmp_path / "sibling"
    sibling.mkdir()
    (sibling / f"{GOOD}.npy").write_bytes(b"user data")
    before = {"corpus": tree_hashes(corpus), "sibling": tree_hashes(sibling)}
    out = tmp_path / "out"

    result = run_motionkit("convert", "aist++", corpus, out, "-j", 2, "-q")

    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.splitlines()
    must_fail = {seq_id for seq_id, kind in expected.items() if kind not in ("bit_flipped", "good_link")}
    for seq_id in must_fail:
        mentions = [line for line in lines if line.strip().startswith(seq_id + ":")]
        assert len(mentions) == 1, (expected[seq_id], mentions)
    errors = (out / "errors.csv").read_text().splitlines()[1:]
    failed = {line.split(",", 1)[0] for line in errors}
    assert must_fail <= failed and len(errors) == len(failed)
    # The good clips: converted, identical to the clean demo conversion.
    for folder in ("new_joint_vecs", "joints60"):
        clean = np.load(demo / "out" / folder / f"{GOOD}.npy")
        np.testing.assert_array_equal(np.load(out / folder / f"{GOOD}.npy"), clean)
        np.testing.assert_array_equal(np.load(out / folder / "gBR_sBM_cAll_d01_mBR0_ch60.npy"), clean)
    for seq_id in must_fail:
        assert not (out / "new_joint_vecs" / f"{seq_id}.npy").exists()
    assert {"corpus": tree_hashes(corpus), "sibling": tree_hashes(sibling)} == before


def _zip_bomb_model(path: Path) -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("v_template.npy", "w", force_zip64=True) as member:
            npy_format.write_array_header_2_0(member, {"descr": "<f8", "fortran_order": False,
                                                       "shape": (10**10, 3)})
            block = b"\x00" * (1 << 20)
            for _ in range(8):
                member.write(block)
    return path


@pytest.mark.parametrize("kind, message", [
    ("zip_bomb.npz", "v_template]: header claims shape (10000000000, 3)"),
    ("forged.pkl", "holds dtype '|O'"),
    ("zero.pkl", "not a regular file (a character device)"),
    ("fifo.pkl", "not a regular file (a FIFO)"),
])
def test_hostile_body_model_files_are_one_line_errors(demo, tmp_path, kind, message):
    model = tmp_path / kind
    if kind == "zip_bomb.npz":
        _zip_bomb_model(model)
    elif kind == "forged.pkl":
        model.write_bytes(forged.object_array_from_raw_bytes())
    elif kind == "zero.pkl":
        model.symlink_to("/dev/zero")
    else:
        os.mkfifo(model)
    result = run_motionkit("convert", "aist++", demo / "aist", tmp_path / "out", "--body-model", model, "-q")
    assert result.returncode == 1
    error_lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(error_lines) == 1 and "Traceback" not in result.stderr
    assert str(model) in error_lines[0] and message in error_lines[0]
    assert not (tmp_path / "out" / "new_joint_vecs").exists()


def _eval_mutation(kind: str, path: Path, good: Path):
    data = good.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "bit_flipped_header":
        path.write_bytes(data[:8] + bytes([data[8] ^ 0x20]) + data[9:])
    elif kind == "huge_header":
        with open(path, "wb") as handle:
            npy_format.write_array_header_1_0(handle, {"descr": "<f4", "fortran_order": False,
                                                       "shape": (10**9, 263)})
            handle.write(data[128:])
    elif kind == "object":
        np.save(path, np.array([None, 1], dtype=object), allow_pickle=True)
    elif kind == "wrong_shape":
        np.save(path, np.zeros((40, 17), dtype=np.float32))
    elif kind == "dev_zero_link":
        path.symlink_to("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()


# Each case is one CLI run (~2 s); the list covers every reader path once.
EVAL_CASES = ["truncated", "bit_flipped_header", "huge_header", "wrong_shape", "dev_zero_link", "folder"]


@pytest.mark.parametrize("where", ["pred", "gt"])
def test_mutated_eval_inputs_are_one_line_errors_naming_the_file(demo, tmp_path, where):
    converted = demo / "out"
    pred = tmp_path / "pred"
    shutil.copytree(converted / "new_joint_vecs", pred)
    gt = tmp_path / "gt"
    shutil.copytree(converted / "joints60", gt)
    good = (pred if where == "pred" else gt) / f"{GOOD}.npy"
    target_dir = pred if where == "pred" else gt
    cases = EVAL_CASES if where == "pred" else ["empty", "object", "fifo"]
    for kind in cases:
        bad = target_dir / f"zz_{kind}.npy"
        _eval_mutation(kind, bad, good)
        before = tree_hashes(tmp_path)
        result = run_motionkit("eval", "--pred", pred, "--gt", gt, "--metric", "fid_k", "--metric", "div_k")
        assert result.returncode == 1, (kind, result.stdout, result.stderr)
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and "Traceback" not in result.stderr, (kind, result.stderr)
        assert str(bad) in lines[0], (kind, lines[0])
        assert tree_hashes(tmp_path) == before
        if bad.is_dir() and not bad.is_symlink():
            bad.rmdir()
        else:
            bad.unlink()
    result = run_motionkit("eval", "--pred", pred, "--gt", gt, "--metric", "fid_k", "--format", "json")
    assert result.returncode == 0, result.stderr


# --------------------------------------------------------------------------- every other command that reads a file
# (issue 21): the same mutations of each command's input, all in one RLIMIT_AS subprocess (tests/cli_cases.py).

FILE_MUTATIONS = ["truncated", "empty", "bit_flipped_header", "huge_header", "object", "dev_zero_link", "fifo"]


def _npz_mutation(kind: str, path: Path, good: Path):
    """The .npz counterparts of :func:`_eval_mutation` (a zip-bomb header for ``huge_header``)."""
    data = good.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "bit_flipped_header":
        at = data.index(b"\x93NUMPY") + 8  # the first member's .npy header length (CRC then fails too)
        path.write_bytes(data[:at] + bytes([data[at] ^ 0x20]) + data[at + 1:])
    elif kind == "huge_header":
        with zipfile.ZipFile(path, "w") as archive:
            with archive.open("smpl_poses.npy", "w") as member:
                npy_format.write_array_header_1_0(member, {"descr": "<f8", "fortran_order": False,
                                                           "shape": (10**9, 72)})
            archive.writestr("smpl_trans.npy", data[:0])
    elif kind == "object":
        np.savez(path, smpl_poses=np.array([None] * 72, dtype=object).reshape(1, 72), smpl_trans=np.zeros((1, 3)))
    else:
        _eval_mutation(kind, path, good)


def _mutated(kind: str, folder: Path, good: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    (_npz_mutation if good.suffix == ".npz" else _eval_mutation)(kind, path, good)
    return path


@pytest.fixture(scope="module")
def good_inputs(demo, tmp_path_factory):
    from motionkit.synthetic import walking

    root = tmp_path_factory.mktemp("good")
    features = demo / "out" / "new_joint_vecs" / f"{GOOD}.npy"
    joints = root / "joints.npy"
    np.save(joints, walking(20))
    params = root / "params.npz"
    np.savez(params, smpl_poses=np.zeros((5, 72)), smpl_trans=np.zeros((5, 3)), fps=np.array([20.0]))
    return {"features": features, "joints": joints, "params": params}


def test_mutated_inputs_of_every_file_command_are_one_line_errors(demo, good_inputs, tmp_path):
    from cli_cases import run_cases

    commands = {  # name -> (good input, argv with {input} and {out})
        "render": (good_inputs["features"], ["render", "{input}", "-o", "{out}.gif", "--size", "64"]),
        "plot_features": (good_inputs["features"], ["plot", "features", "{input}", "-o", "{out}.png"]),
        "plot_beats": (good_inputs["joints"], ["plot", "beats", "{input}", "--music", demo / "aist" / "music",
                                                "-o", "{out}.png", "--fps", "60"]),
        "fit": (good_inputs["joints"], ["fit", "smpl", "{input}", "{out}.npz", "--max-evaluations", "1"]),
        "export_bvh": (good_inputs["joints"], ["export", "bvh", "{input}", "{out}.bvh", "--rotations", "ik"]),
        "export_mesh": (good_inputs["params"], ["export", "mesh", "{input}", "{out}.glb"]),
        "render_overlay": (good_inputs["joints"], ["render", good_inputs["joints"], "--overlay", "{input}",
                                                   "-o", "{out}.gif", "--size", "64"]),
    }
    cases, expected = [], []
    for name, (good, argv) in commands.items():
        for kind in FILE_MUTATIONS:
            bad = _mutated(kind, tmp_path / name, good, f"{GOOD}_{kind}{good.suffix}")
            out = tmp_path / "out" / f"{name}_{kind}"
            cases.append(["motionkit", *(str(a).replace("{input}", str(bad)).replace("{out}", str(out))
                                         for a in argv)])
            expected.append((name, kind, bad, out))
    (tmp_path / "out").mkdir()
    before = tree_hashes(tmp_path)
    results = run_cases(cases, timeout=60)
    for (name, kind, bad, out), result in zip(expected, results):
        lines = [line for line in result["stderr"].splitlines() if line.strip()]
        assert result["status"] == 1, (name, kind, result)
        assert len(lines) == 1 and "Traceback" not in result["stderr"], (name, kind, result["stderr"])
        assert str(bad) in lines[0] or bad.name in lines[0], (name, kind, lines[0])
    assert tree_hashes(tmp_path) == before  # nothing written, nothing outside touched
    assert max(result["peak_mb"] for result in results) < 1500


def test_mutated_files_in_folders_fail_by_name(demo, tmp_path):
    """features mirror, eval --format html, convert humanml3d and ConvertedFolder (mcm train) on mutated files."""
    import csv

    from cli_cases import run_cases

    good = demo / "out" / "new_joint_vecs" / f"{GOOD}.npy"
    mirror_in, pred = tmp_path / "mirror_in", tmp_path / "pred"
    shutil.copytree(demo / "out" / "new_joint_vecs", pred)
    os.mkfifo(pred / "zz_fifo.npy")
    for kind in FILE_MUTATIONS:
        _mutated(kind, mirror_in, good, f"zz_{kind}.npy")
    shutil.copy(good, mirror_in / f"{GOOD}.npy")
    data = tmp_path / "data"
    shutil.copytree(demo / "out", data, ignore=shutil.ignore_patterns("joints60", "audio_features"))
    (data / "Mean.npy").unlink()
    _mutated("truncated", data, demo / "out" / "Mean.npy", "Mean.npy")
    hml = tmp_path / "hml"
    amass = hml / "amass" / "CMU" / "01"
    rows = ["source_path,start_frame,end_frame,new_name"]
    good_npz = hml / "good.npz"
    hml.mkdir()
    np.savez(good_npz, poses=np.zeros((40, 156)), trans=np.zeros((40, 3)), betas=np.zeros(16), gender=np.array("male"),
             mocap_framerate=np.array(120.0))
    for kind in FILE_MUTATIONS:
        _mutated(kind, amass, good_npz, f"{kind}_poses.npz")
        rows.append(f"./pose_data/CMU/01/{kind}_poses.npy,0,2,h_{kind}.npy")
    (hml / "index.csv").write_text("\n".join(rows) + "\n")
    for folder in ("texts", "models"):
        (hml / folder).mkdir()
    mirror, html, convert, train = run_cases([
        ["motionkit", "features", "mirror", mirror_in, tmp_path / "mirrored"],
        ["motionkit", "eval", "--pred", pred, "--format", "html", "--out", tmp_path / "r.html", "--metric", "fid_k",
         "--gt", demo / "out"],
        ["motionkit", "convert", "humanml3d", tmp_path / "hml_out", "--amass", hml / "amass", "--index",
         hml / "index.csv", "--texts", hml / "texts", "--body-models", hml / "models", "--no-mirror", "-j", "1", "-q",
         "--allow-empty-split"],
        ["mcm", "train", "--data", data, "--stage", "text", "--steps", "1", "--out", tmp_path / "m.pt"],
    ], timeout=120)
    assert mirror["status"] == 1 and f"1 mirrored, 0 already done, {len(FILE_MUTATIONS)} failed" in mirror["stderr"]
    assert all(f"zz_{kind}.npy:" in mirror["stderr"] for kind in FILE_MUTATIONS) and "Traceback" not in mirror["stderr"]
    assert [p.name for p in (tmp_path / "mirrored").iterdir()] == [f"M{GOOD}.npy"]
    for result in (html, train):
        lines = [line for line in result["stderr"].splitlines() if line.strip()]
        assert result["status"] == 1 and len(lines) == 1 and "Traceback" not in result["stderr"], result
    assert "zz_fifo.npy: not a regular file (a FIFO)" in html["stderr"] and not (tmp_path / "r.html").exists()
    assert "Mean.npy" in train["stderr"] and not (tmp_path / "m.pt").exists()
    assert convert["status"] == 1 and "Traceback" not in convert["stderr"], convert["stderr"]
    with open(tmp_path / "hml_out" / "errors.csv", newline="") as handle:
        errors = {row["id"]: row["error"] for row in csv.DictReader(handle)}
    assert set(errors) == {f"h_{kind}" for kind in FILE_MUTATIONS}
    for kind in FILE_MUTATIONS:
        assert f"{kind}_poses.npz" in errors[f"h_{kind}"], errors[f"h_{kind}"]
