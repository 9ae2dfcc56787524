"""Re-run the ten hand-made mutants of issue 25 and check that a named test kills each one.

Each mutant is one textual change of the current source.  For each, the script copies the
checkout (tracked files) into a temporary folder with a ``shared/`` link beside it, applies the
change, runs the named tests there with the copy first on ``PYTHONPATH``, and reports whether they
failed (killed) or passed (survived).  The unmutated copy is run first: a test that fails on the
real code proves nothing.  A change whose text is no longer in the source is reported as stale,
not skipped silently.

    python scripts/hand_mutants.py            # all ten
    python scripts/hand_mutants.py 4 9        # some rows

Exit status 1 when a mutant survives, a change is stale or a test fails on the real code.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]

#: row -> (file, original text, mutated text, tests that must fail on the mutant).
MUTANTS: dict[int, tuple[str, str, str, list[str]]] = {
    1: ("motionkit/viz/scene.py",
        'CHAIN_COLOURS = ("#d62728", "#1f3fbf", "#202020",', 'CHAIN_COLOURS = ("#1f3fbf", "#d62728", "#202020",',
        ["tests/test_pinned_round4_pictures.py::test_each_chain_is_drawn_in_the_colour_of_its_side"]),
    2: ("motionkit/viz/scene.py", "{frame / fps:.2f} s", "{(frame + 1) / fps:.2f} s",
        ["tests/test_pinned_round4_pictures.py::test_the_counter_drawn_on_a_frame_says_its_time"]),
    3: ("motionkit/export/bvh.py", 'f"Frame Time: {1.0 / fps:.8f}"', 'f"Frame Time: {1.0 / round(fps):.8f}"',
        ["tests/test_pinned_round4_pictures.py::test_bvh_frame_time_of_a_fractional_frame_rate"]),
    # The fit of this round has no prior any more (closed-form IK + Newton refinement); the same
    # bug -- rotations off about a bone while every joint stays put -- is a single-child joint
    # swung in the world frame instead of its parent's: the bone lands where it did, the twist not.
    4: ("motionkit/body/ik.py",
        "            world[joint] = xp.matmul(world[parent], swing_matrices(xp, rest_bone / np.linalg.norm(rest_bone),\n"
        "                                                                  local_bone))\n",
        "            world[joint] = swing_matrices(xp, rest_bone / np.linalg.norm(rest_bone), bone)\n",
        ["tests/test_body_fit.py::test_fitted_rotations_are_the_true_pelvis_and_spine3_and_twist_free_swings"]),
    5: ("motionkit/evaluation/dance_protocol.py", '    if protocol != "fact":\n        joints = zero_start(joints)',
        '    if protocol == "bailando":\n        joints = zero_start(joints)',
        ["tests/test_pinned_round4_dance.py::test_edge_protocol_features_are_bailandos_zero_started_ones"]),
    6: ("motionkit/evaluation/dance_protocol.py", "beats[beats < joints_60fps.shape[0] - 1]",
        "beats[beats < joints_60fps.shape[0]]",
        ["tests/test_pinned_round4_dance.py::test_bailando_keeps_music_beats_inside_the_speed_curve"]),
    7: ("motionkit/evaluation/dance.py", "        candidates.append(music_id)\n",
        "        candidates.insert(0, music_id)\n",
        ["tests/test_pinned_round4_dance.py::test_a_clips_own_music_is_preferred_to_the_shared_music_of_its_id",
         "tests/test_pinned_round4_dance.py::test_find_music_order"]),
    8: ("motionkit/evaluation/dance_protocol.py", "range(0, joints_30fps.shape[0] - window + 1, window)",
        "range(0, joints_30fps.shape[0] - window, window)",
        ["tests/test_pinned_round4_dance.py::test_edge_pfc_averages_every_whole_5s_window"]),
    9: ("motionkit/convert/staging.py", "    except BaseException:\n        os.unlink(temporary)\n        raise\n",
        "    except BaseException:\n        pass\n",
        ["tests/test_pinned_round4_convert.py::test_a_write_that_fails_in_one_file_leaves_nothing_of_the_clip",
         "tests/test_pinned_round4_convert.py::test_a_clip_whose_feature_file_cannot_be_written_fails_and_is_not_done"]),
    10: ("motionkit/convert/jobs.py",
         '    return {"input_sha256": input_sha, "fingerprint": state.fingerprint,\n',
         '    return {"input_sha256": input_sha} or {"fingerprint": state.fingerprint,\n',
         ["tests/test_pinned_round4_convert.py::test_new_music_redoes_the_clips_of_its_track_only",
          "tests/test_convert_humanml3d.py::test_rerun_with_another_option_redoes_every_clip"]),
}


def _copy_checkout(destination: Path) -> Path:
    """Tracked files of the checkout under ``destination/repo``, with ``destination/shared`` linked."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO_ROOT, check=True, capture_output=True).stdout
    repo = destination / "repo"
    for name in filter(None, files.decode().split("\0")):
        source = REPO_ROOT / name
        if source.is_file():
            (repo / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, repo / name)
    shared = REPO_ROOT.parent / "shared"
    if shared.exists():
        (destination / "shared").symlink_to(shared.resolve())
    return repo


def _tests_fail(repo: Path, tests: list[str]) -> tuple[bool, str]:
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo), str(repo / "models" / "mcm" / "src")])}
    check = subprocess.run([sys.executable, "-c", "import motionkit; print(motionkit.__file__)"], cwd=repo,
                           env=environment, capture_output=True, text=True, check=True)
    if not check.stdout.strip().startswith(str(repo)):
        raise SystemExit(f"the copy's motionkit is not the one imported: {check.stdout.strip()}")
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                            cwd=repo, env=environment, capture_output=True, text=True)
    return result.returncode != 0, result.stdout.strip().splitlines()[-1] if result.stdout.strip() else ""


def main(rows: list[int]) -> int:
    bad = 0
    with tempfile.TemporaryDirectory(prefix="motionkit-hand-mutants-") as folder:
        repo = _copy_checkout(Path(folder))
        all_tests = sorted({test for row in rows for test in MUTANTS[row][3]})
        failed, summary = _tests_fail(repo, all_tests)
        if failed:
            print(f"the tests fail on the unmutated code ({summary}): nothing to measure")
            return 1
        for row in rows:
            relative, original, mutated, tests = MUTANTS[row]
            path = repo / relative
            source = path.read_text(encoding="utf-8")
            if source.count(original) != 1:
                print(f"row {row:2d}: STALE -- the original text occurs {source.count(original)}x in {relative}")
                bad += 1
                continue
            path.write_text(source.replace(original, mutated), encoding="utf-8")
            try:
                killed, summary = _tests_fail(repo, tests)
            finally:
                path.write_text(source, encoding="utf-8")
            print(f"row {row:2d}: {'killed  ' if killed else 'SURVIVED'} {relative}: {summary}")
            print(f"         by {', '.join(test.split('::')[-1] for test in tests)}")
            bad += not killed
    return 1 if bad else 0


if __name__ == "__main__":
    chosen = [int(arg) for arg in sys.argv[1:]] or sorted(MUTANTS)
    unknown = [row for row in chosen if row not in MUTANTS]
    if unknown:
        raise SystemExit(f"no such rows: {unknown} (rows are {sorted(MUTANTS)})")
    raise SystemExit(main(chosen))
