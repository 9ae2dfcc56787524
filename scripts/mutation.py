#!/usr/bin/env python
"""Mutation testing of motionkit's numerical core with mutmut (on demand, not in CI).

Usage (from the repository root, with mutmut 3.x installed: ``pip install -e .[mutation]``)::

    python scripts/mutation.py                          # every module, every mutant
    python scripts/mutation.py features/resample.py     # one module
    python scripts/mutation.py --sample 40 --seed 16    # 40 random mutants per module
    python scripts/mutation.py --report-only            # rebuild the report from stored results

Each module is mutated in a throw-away copy of the checkout (``--workdir``,
default ``/tmp/motionkit-mutation``), so the working tree is never touched.
mutmut runs the module's few test files (``MODULES`` below) once to learn which
test reaches which function, then runs, for every mutant, only the tests that
reach the mutated function, one mutant at a time (``--max-children 1``), under
``nice -n 19`` with one BLAS / OpenMP / torch thread.

Functions that only run in worker processes (``motionkit.parallel.map_jobs``)
are credited to the tests that start the workers by the pytest plugin
``scripts/mutmut_worker_hits.py``; without it mutmut's stats run never sees
them and reports their mutants as "no tests".

Results are stored per module in ``<workdir>/results/<module>.json``; the
report (``--report``, default ``<workdir>/mutation_report.md``) lists, per
module, the mutants, killed (a failing test, a timeout or a crash), equivalent
(listed with a reason in ``scripts/mutation_equivalents.json``), survived and
the score ``killed / (mutants - equivalent)``, then every surviving mutant
with its diff.  ``docs/mutation_testing.md`` keeps the committed table.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
EQUIVALENTS_FILE = REPO_ROOT / "scripts" / "mutation_equivalents.json"
MCM_ROOT = Path("models/mcm")
CLI_PACKAGE = "motionkit_cli"

#: Module (relative to motionkit/, to models/mcm/src/mcm/ as ``mcm/...``, or the CLI package
#: ``motionkit_cli`` as ``cli/...``) -> the test files that exercise it (missing files are
#: skipped).  mutmut narrows these further to the tests that reach the mutated function.
#: The MCM training tests are left out (minutes per mutant).  Modules with no mutant at all
#: (``exceptions.py``, ``folder_layout.py``, ``audio/constants.py``, the re-export modules
#: ``convert/audio.py`` / ``demo.py`` / ``pool.py`` and the ``__init__.py`` files) are not listed.
MODULES: dict[str, list[str]] = {
    "features/layout.py": ["tests/test_layout_stats.py", "tests/test_hml263.py", "tests/test_pinned_features.py",
                           "tests/test_pinned_merged.py"],
    "features/batch.py": ["tests/test_pinned_batch.py", "tests/test_pinned_round3_batch.py"],
    "features/resample.py": ["tests/test_resample.py", "tests/test_pinned_resample.py", "tests/test_pinned_merged.py",
                             "tests/test_features_torch.py", "tests/test_pinned_round3_features.py"],
    "features/kinetic.py": ["tests/test_dance_features.py", "tests/test_pinned_features.py",
                            "tests/test_pinned_round3_features.py"],
    "features/geometric.py": ["tests/test_dance_features.py", "tests/test_pinned_geometric.py"],
    "features/beats.py": ["tests/test_dance_beats.py", "tests/test_dance_pfc.py", "tests/test_pinned_beats.py",
                          "tests/test_pinned_merged.py", "tests/test_hostile_eval.py", "tests/test_hostile_values.py",
                          "tests/test_pinned_round3_features.py"],
    "features/humanml3d.py": ["tests/test_hml263.py", "tests/test_pinned_features.py", "tests/test_layout_stats.py",
                              "tests/test_pinned_merged.py",
                              "tests/test_features_torch.py", "tests/test_hml263_degenerate.py",
                              "tests/test_pinned_round3_hml263.py", "tests/test_pinned_round3_hml263_api.py"],
    # Not the music-beat pins of test_pinned_merged.py: librosa's own numba code fails under NUMBA_DISABLE_JIT.
    "features/_hml263_kernel.py": ["tests/test_hml263.py", "tests/test_pinned_features.py",
                                   "tests/test_hml263_degenerate.py", "tests/test_pinned_round3_hml263.py"],
    "audio/beats.py": ["tests/test_dance_beats.py", "tests/test_pinned_beats.py", "tests/test_hostile_values.py",
                       "tests/test_pinned_merged.py", "tests/test_pinned_audio.py"],
    "features/stillness.py": ["tests/test_hostile_eval.py", "tests/test_dance_beats.py", "tests/test_pinned_beats.py",
                              "tests/test_pinned_merged.py", "tests/test_hostile_values.py",
                              "tests/test_pinned_round3_metrics.py"],
    "features/mirror.py": ["tests/test_mirror.py", "tests/test_pinned_round3_features.py"],
    "metrics/bas.py": ["tests/test_dance_beats.py", "tests/test_pinned_metrics.py", "tests/test_hostile_values.py",
                       "tests/test_pinned_merged.py", "tests/test_pinned_round3_metrics.py"],
    "metrics/diversity.py": ["tests/test_dance_fid.py", "tests/test_t2m_metrics.py", "tests/test_pinned_metrics.py",
                             "tests/test_pinned_round3_metrics.py"],
    "metrics/fid.py": ["tests/test_dance_fid.py", "tests/test_t2m_metrics.py", "tests/test_pinned_metrics.py",
                       "tests/test_pinned_round5_speech.py",
                       "tests/test_pinned_round3_metrics.py"],
    "metrics/pfc.py": ["tests/test_dance_pfc.py", "tests/test_pinned_metrics.py",
                       "tests/test_pinned_round3_metrics.py"],
    "metrics/t2m.py": ["tests/test_t2m_metrics.py", "tests/test_pinned_metrics.py",
                       "tests/test_pinned_round3_metrics.py"],
    "body/rest.py": ["tests/test_body_fk.py", "tests/test_body_model_files.py"],
    "body/kinematics.py": ["tests/test_body_fk.py", "tests/test_pinned_body.py",
                           "tests/test_pinned_round3_body.py"],
    "body/model_files.py": ["tests/test_body_model_files.py", "tests/test_pinned_body.py", "tests/test_hostile_io.py",
                            "tests/test_hostile_pickle.py", "tests/test_pinned_round3_body.py"],
    "body/lbs.py": ["tests/test_body_lbs.py", "tests/test_pinned_round3_body.py"],
    # Not test_fuzz_files.py: about a minute per mutant (the featurisation of its mutated corpus).
    "body/safe_pickle.py": ["tests/test_body_model_files.py", "tests/test_pinned_body.py", "tests/test_hostile_pickle.py",
                            "tests/test_pinned_round3_pickle.py", "tests/test_pinned_round3_body.py"],
    "mcm/diffusion.py": ["tests/test_mcm_diffusion.py", "tests/test_pinned_diffusion.py"],
    "mcm/layers.py": ["tests/test_mcm_model.py", "tests/test_pinned_model.py"],
    "mcm/model.py": ["tests/test_mcm_model.py", "tests/test_pinned_model.py", "tests/test_pinned_round3_mcm.py"],
    # --- Outside the numerical core (issue 25).  Selections of in-process tests; the subprocess /
    # video / training tests are left out where a faster file pins the same code (seconds per
    # mutant are recorded in each result: "seconds" / mutants).
    "metrics/validation.py": ["tests/test_pinned_round4_util.py", "tests/test_pinned_round3_metrics.py",
                              "tests/test_t2m_metrics.py", "tests/test_pinned_metrics.py"],
    "io.py": ["tests/test_hostile_io.py", "tests/test_hostile_pickle.py", "tests/test_pinned_round3_pickle.py",
              "tests/test_pinned_body.py", "tests/test_pinned_round3_body.py", "tests/test_hostile_eval.py",
              "tests/test_body_model_files.py", "tests/test_pinned_round4_io.py", "tests/test_pinned_round5_io.py"],
    "util.py": ["tests/test_pinned_metrics.py", "tests/test_pinned_round3_metrics.py", "tests/test_pinned_features.py",
                "tests/test_pinned_round3_features.py", "tests/test_hostile_values.py", "tests/test_pinned_batch.py",
                "tests/test_pinned_beats.py", "tests/test_pinned_resample.py", "tests/test_pinned_round4_util.py",
                "tests/test_pinned_round5_util.py"],
    "aist_names.py": ["tests/test_aist_names.py", "tests/test_pinned_beats.py", "tests/test_convert_mirror.py",
                      "tests/test_pinned_round4_dance.py", "tests/test_pinned_round4_util.py",
                      "tests/test_pinned_round5_util.py"],
    # Not test_parallel.py's featurisation test nor test_pinned_batch.py: 10-40 s per mutant (the
    # numba kernels compiled again in every worker of the mutated copy).
    "parallel.py": ["tests/test_pinned_round4_util.py", "tests/test_pinned_round5_util.py",
                    "tests/test_pinned_round3_batch.py",
                    "tests/test_parallel.py::test_results_in_order_in_process_and_in_a_pool",
                    "tests/test_parallel.py::test_a_crashed_worker_fails_only_its_item"],
    "report.py": ["tests/test_pinned_round4_report.py", "tests/test_t2m_evaluation.py", "tests/test_hostile_eval.py"],
    "skeleton.py": ["tests/test_skeleton.py", "tests/test_hml263.py", "tests/test_pinned_round4_util.py"],
    "rotations.py": ["tests/test_rotations.py", "tests/test_pinned_features.py", "tests/test_pinned_body.py",
                     "tests/test_body_fk.py"],
    "_array_api.py": ["tests/test_features_torch.py", "tests/test_pinned_round3_hml263_api.py",
                      "tests/test_pinned_merged.py", "tests/test_resample.py", "tests/test_pinned_resample.py"],
    "synthetic.py": ["tests/test_hml263.py", "tests/test_hml263_degenerate.py", "tests/test_parallel.py",
                     "tests/test_aist_names.py", "tests/test_pinned_round4_util.py"],
    "audio/features.py": ["tests/test_convert_aistpp.py", "tests/test_convert_texts.py", "tests/test_convert_mirror.py"],
    "features/bounds.py": ["tests/test_pinned_round4_util.py", "tests/test_dance_features.py", "tests/test_pinned_metrics.py",
                           "tests/test_pinned_round3_metrics.py", "tests/test_hostile_values.py",
                           "tests/test_pinned_round3_features.py"],
    "body/warm_start.py": ["tests/test_body_fit.py"],
    "body/fit.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/ik.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/refine.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/tree_solve.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/shape_fit.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/pose_resample.py": ["tests/test_body_fit.py", "tests/test_fit_command.py"],
    "body/face.py": ["tests/test_speech_eval.py", "tests/test_speech_metrics.py"],
    "skeleton_spec.py": ["tests/test_pinned_round5_skeleton.py", "tests/test_skeleton_spec.py", "tests/test_convert_hands.py", "tests/test_t2m_kit_evaluator.py",
                         "tests/test_hml263.py"],
    "audio/files.py": ["tests/test_hostile_round2.py", "tests/test_convert_aistpp.py", "tests/test_speech_eval.py"],
    "audio/onsets.py": ["tests/test_pinned_round5_onsets.py", "tests/test_speech_metrics.py", "tests/test_speech_eval.py"],
    # Co-speech (issue 24) and the user study (issue 26).
    "metrics/beat_consistency.py": ["tests/test_pinned_round5_bc.py", "tests/test_speech_metrics.py",
                                    "tests/test_speech_eval.py"],
    "metrics/face.py": ["tests/test_pinned_round5_face.py", "tests/test_speech_metrics.py", "tests/test_speech_eval.py"],
    "metrics/fgd.py": ["tests/test_pinned_round5_speech.py", "tests/test_speech_metrics.py",
                       "tests/test_speech_eval.py"],
    "metrics/l1div.py": ["tests/test_pinned_round5_speech.py", "tests/test_speech_metrics.py",
                         "tests/test_speech_eval.py"],
    "metrics/srgr.py": ["tests/test_pinned_round5_srgr.py", "tests/test_speech_metrics.py",
                        "tests/test_speech_eval.py"],
    "evaluation/speech.py": ["tests/test_speech_eval.py"],
    "evaluation/speech_inputs.py": ["tests/test_speech_eval.py"],
    "evaluation/speech_protocol.py": ["tests/test_speech_eval.py", "tests/test_speech_metrics.py"],
    "evaluation/speech_scoring.py": ["tests/test_speech_eval.py", "tests/test_speech_metrics.py"],
    "speech/_torch.py": ["tests/test_speech_encoder.py", "tests/test_speech_eval.py"],
    "speech/encoder.py": ["tests/test_speech_encoder.py", "tests/test_speech_eval.py"],
    "speech/networks.py": ["tests/test_speech_encoder.py", "tests/test_speech_eval.py"],
    "speech/topology.py": ["tests/test_speech_encoder.py"],
    "viz/speech_beats_plot.py": ["tests/test_speech_eval.py"],
    **{f"study/{name}.py": ["tests/test_study_make.py", "tests/test_study_plan.py", "tests/test_study_score.py"]
       for name in ("answers", "inputs", "make", "media", "page", "page_assets", "plan", "questions", "rater_order",
                    "report", "score")},
    "viz/scene.py": ["tests/test_pinned_round4_pictures.py", "tests/test_viz_pictures.py"],
    "viz/motion_input.py": ["tests/test_viz_pictures.py", "tests/test_viz_plots.py",
                            "tests/test_pinned_round4_pictures.py"],
    "viz/render.py": ["tests/test_viz_pictures.py"],
    "viz/video.py": ["tests/test_viz_pictures.py"],
    "viz/beats_plot.py": ["tests/test_viz_plots.py", "tests/test_viz_report.py"],
    "viz/features_plot.py": ["tests/test_viz_plots.py"],
    "viz/html_report.py": ["tests/test_viz_report.py"],
    "export/bvh.py": ["tests/test_pinned_round4_export.py", "tests/test_export_bvh.py", "tests/test_pinned_round4_pictures.py",
                      "tests/test_hostile_io.py"],
    "export/mesh.py": ["tests/test_pinned_round4_export.py", "tests/test_export_mesh.py"],
    "export/motion_files.py": ["tests/test_export_mesh.py", "tests/test_export_bvh.py", "tests/test_hostile_io.py",
                               "tests/test_pinned_round4_export.py"],
    "export/smpl_params.py": ["tests/test_export_mesh.py", "tests/test_pinned_round4_export.py"],
    "evaluation/dance_protocol.py": ["tests/test_pinned_round4_dance.py", "tests/test_dance_eval.py",
                                     "tests/test_hostile_eval.py", "tests/test_viz_plots.py"],
    "evaluation/dance.py": ["tests/test_pinned_round5_dance_eval.py", "tests/test_dance_eval.py",
                            "tests/test_hostile_eval.py", "tests/test_pinned_round4_dance.py",
                            "tests/test_dance_registry.py", "tests/test_aist_names.py"],
    "evaluation/dance_metrics.py": ["tests/test_dance_registry.py", "tests/test_dance_eval.py",
                                    "tests/test_hostile_eval.py", "tests/test_pinned_round4_dance.py"],
    "evaluation/t2m.py": ["tests/test_t2m_evaluation.py", "tests/test_hostile_eval.py"],
    "t2m/evaluator.py": ["tests/test_t2m_evaluator.py"],
    "t2m/networks.py": ["tests/test_t2m_evaluator.py"],
    "t2m/text.py": ["tests/test_t2m_evaluator.py"],
    "t2m/_torch.py": ["tests/test_t2m_evaluator.py"],
    "_optional_torch.py": ["tests/test_t2m_evaluator.py", "tests/test_speech_encoder.py"],
    "data/captions.py": ["tests/test_data_reader.py", "tests/test_convert_texts.py", "tests/test_pinned_round4_data.py",
                         "tests/test_pinned_round5_io.py"],
    "data/folder.py": ["tests/test_data_reader.py", "tests/test_convert_aistpp.py", "tests/test_pinned_round4_data.py"],
    "data/normalization.py": ["tests/test_data_reader.py", "tests/test_features_torch.py",
                              "tests/test_pinned_round4_data.py"],
    "data/windows.py": ["tests/test_data_reader.py", "tests/test_pinned_round4_data.py"],
    "convert/staging.py": ["tests/test_pinned_round4_convert.py", "tests/test_convert_safety.py",
                           "tests/test_pinned_round5_staging.py"],
    "convert/jobs.py": ["tests/test_pinned_round5_jobs.py", "tests/test_pinned_round4_convert.py", "tests/test_convert_aistpp.py",
                        "tests/test_convert_safety.py", "tests/test_convert_humanml3d.py"],
    "convert/runner.py": ["tests/test_convert_aistpp.py", "tests/test_convert_safety.py",
                          "tests/test_pinned_round4_convert.py"],
    "convert/output_folder.py": ["tests/test_convert_safety.py", "tests/test_convert_aistpp.py"],
    "convert/summary_files.py": ["tests/test_convert_aistpp.py", "tests/test_convert_safety.py",
                                 "tests/test_convert_humanml3d.py"],
    "convert/scan_helpers.py": ["tests/test_convert_aistpp.py", "tests/test_convert_beat2.py",
                                "tests/test_convert_safety.py"],
    "convert/dataset.py": ["tests/test_convert_aistpp.py", "tests/test_convert_beat2.py"],
    "convert/aistpp.py": ["tests/test_convert_aistpp.py", "tests/test_convert_safety.py", "tests/test_convert_mirror.py"],
    "convert/amass.py": ["tests/test_convert_humanml3d.py", "tests/test_body_smplh.py"],
    "convert/humanml3d.py": ["tests/test_convert_humanml3d.py"],
    "convert/beat2.py": ["tests/test_convert_beat2.py"],
    "convert/textgrid.py": ["tests/test_convert_texts.py", "tests/test_convert_beat2.py"],
    "convert/texts.py": ["tests/test_convert_texts.py", "tests/test_convert_aistpp.py"],
    "convert/slicing.py": ["tests/test_pinned_round5_slicing.py", "tests/test_loader_contract.py", "tests/test_chain.py",
                           "tests/test_convert_aistpp.py"],
    "convert/hands.py": ["tests/test_convert_hands.py"],
    "convert/kit.py": ["tests/test_skeleton_spec.py", "tests/test_t2m_kit_evaluator.py", "tests/test_loader_contract.py"],
    "convert/mirroring.py": ["tests/test_convert_mirroring_wrapper.py", "tests/test_convert_mirror.py"],
    # The CLI (package motionkit_cli): CliRunner tests, in process.
    "cli/main.py": ["tests/test_hostile_eval.py", "tests/test_dance_eval.py"],
    "cli/entry.py": ["tests/test_hostile_eval.py", "tests/test_dance_eval.py", "tests/test_convert_safety.py"],
    "cli/output_paths.py": ["tests/test_pinned_round5_cli.py", "tests/test_export_bvh.py", "tests/test_export_mesh.py", "tests/test_hostile_io.py"],
    "cli/eval_cmd.py": ["tests/test_dance_eval.py", "tests/test_hostile_eval.py", "tests/test_t2m_evaluation.py"],
    "cli/convert_cmd.py": ["tests/test_convert_aistpp.py", "tests/test_convert_humanml3d.py",
                           "tests/test_convert_beat2.py", "tests/test_convert_mirror.py"],
    "cli/humanml3d_cmd.py": ["tests/test_convert_humanml3d.py"],
    "cli/export_cmd.py": ["tests/test_export_mesh.py", "tests/test_export_bvh.py", "tests/test_hostile_io.py"],
    "cli/fit_cmd.py": ["tests/test_export_mesh.py"],
    "cli/features_cmd.py": ["tests/test_cli_features.py", "tests/test_hml263_degenerate.py", "tests/test_mirror.py"],
    "cli/mirror_cmd.py": ["tests/test_mirror.py"],
    "cli/render_cmd.py": ["tests/test_viz_cli.py"],
    "cli/plot_cmd.py": ["tests/test_viz_cli.py"],
    "cli/demo_cmd.py": ["tests/test_demo.py"],
    "cli/options.py": ["tests/test_hostile_round2.py", "tests/test_fuzz_api_round2.py"],
    "cli/kit_cmd.py": ["tests/test_skeleton_spec.py", "tests/test_loader_contract.py"],
    "cli/study_cmd.py": ["tests/test_study_make.py", "tests/test_study_score.py"],
    # models/mcm outside the model core.  The training / long-form tests take minutes each; the
    # pinned file holds fast value tests of the same functions.
    "mcm/longform.py": ["tests/test_pinned_round4_mcm.py", "tests/test_pinned_round5_mcm.py",
                        "tests/test_mcm_longform.py::test_plan_covers_the_motion_exactly",
                        "tests/test_mcm_longform.py::test_inpainting_makes_the_overlaps_one_trajectory",
                        "tests/test_mcm_longform.py::test_linear_blend_fades_the_previous_tail_out"],
    "mcm/sample.py": ["tests/test_pinned_round4_mcm.py", "tests/test_pinned_round5_checkpoint.py"],
    "mcm/checkpoint.py": ["tests/test_pinned_round4_mcm.py", "tests/test_pinned_round5_checkpoint.py"],
    "mcm/config.py": ["tests/test_pinned_round4_mcm.py", "tests/test_mcm_model.py", "tests/test_pinned_round3_mcm.py"],
    "mcm/text.py": ["tests/test_mcm_text.py", "tests/test_pinned_round4_mcm.py"],
    "mcm/geometry_loss.py": ["tests/test_geometry_loss.py"],
    "mcm/eval_aist.py": ["tests/test_mcm_eval_aist.py"],
    "mcm/eval_t2m.py": ["tests/test_mcm_eval_t2m.py"],
    "mcm/synthetic.py": ["tests/test_geometry_loss.py", "tests/test_pinned_round4_mcm.py"],
    "mcm/eval_beat2.py": ["tests/test_mcm_eval_beat2.py"],
    "mcm/cli.py": ["tests/test_mcm_cospeech.py", "tests/test_mcm_eval_aist.py"],
    "mcm/train.py": ["tests/test_mcm_scaling.py", "tests/test_mcm_cospeech.py"],
}

#: Extra environment of a module's runs.  The compiled loops run as plain Python
#: under NUMBA_DISABLE_JIT (numba cannot compile mutmut's trampolines).
MODULE_ENV: dict[str, dict[str, str]] = {"features/_hml263_kernel.py": {"NUMBA_DISABLE_JIT": "1"}}

#: Wall-clock seconds one mutant's tests may run before the mutant is stopped (SIGXCPU: recorded
#: by mutmut as a timeout).  The slowest selections take about 60 s per mutant on a loaded machine.
MUTANT_WALL_SECONDS = 240.0

#: mutmut exit codes (mutmut.stats.status_by_exit_code) -> our three outcomes.
KILLED_STATUSES = {"killed", "timeout", "segfault"}
SINGLE_THREAD_ENV = {
    name: "1"
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
}


def _layout(module: str) -> tuple[Path, str, list[str]]:
    """(project dir inside the copy, mutmut source path, path to mutate) of one module.

    ``cli/...`` is the package ``motionkit_cli`` (``package-dir`` in pyproject.toml): the copy
    holds it a second time under that name, so that the tests' ``import motionkit_cli`` finds
    the mutated copy before the editable install's mapping to the checkout's ``cli/``.
    """
    if module.startswith("mcm/"):
        return MCM_ROOT, "src", [f"src/{module}"]
    if module.startswith("cli/"):
        return Path("."), CLI_PACKAGE, [f"{CLI_PACKAGE}/{module.removeprefix('cli/')}"]
    return Path("."), "motionkit", [f"motionkit/{module}"]


def _copy_checkout(dest: Path) -> None:
    """Tracked and untracked-but-not-ignored files of the checkout, into ``dest``."""
    listing = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"],
        cwd=REPO_ROOT, check=True, capture_output=True,
    ).stdout.decode().split("\0")
    for name in filter(None, listing):
        source = REPO_ROOT / name
        if source.is_file() and not source.is_symlink():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)


def _prepare(module: str, workdir: Path) -> Path:
    """A fresh copy of the checkout with a mutmut config for ``module``; returns mutmut's cwd."""
    copy = workdir / module.replace("/", "__").removesuffix(".py")
    if copy.exists():
        shutil.rmtree(copy)
    copy.mkdir(parents=True)
    _copy_checkout(copy)
    # tests/conftest.py finds the real sample data beside the repository root,
    # which for the mutated copy is the mutants/ folder.
    shared = (REPO_ROOT.parent / "shared").resolve()
    if shared.is_dir():
        (copy / "shared").symlink_to(shared)
    project, source, only = _layout(module)
    if source == CLI_PACKAGE:
        shutil.copytree(copy / "cli", copy / CLI_PACKAGE)
    # An entry may name one test (``path::name``): the fast tests of a file whose others take minutes.
    tests = [t for t in MODULES[module] if (copy / project / t.partition("::")[0]).is_file()]
    # Beside tests/ (mutmut's default): the root conftest.py (one torch thread), cli/ (which a
    # few tests import as ``cli.main``), scripts/ and docs/ (the co-speech worked example runs
    # scripts/cospeech_example.py and compares its numbers with docs/cospeech_metrics.md).
    also_copy = [name for name in ("conftest.py", "cli", "scripts", "docs") if (copy / project / name).exists()]
    config = [
        "[mutmut]",
        f"source_paths = {source}",
        "only_mutate = " + "\n    ".join(only),
        *(["also_copy = " + "\n    ".join(also_copy)] if also_copy else []),
        "pytest_add_cli_args_test_selection = " + "\n    ".join(tests),
        # One argument per line: mutmut passes a one-line value to pytest as a single argument.
        # mutmut_worker_hits credits tests with what their worker processes run (see that file).
        "pytest_add_cli_args = " + "\n    ".join(["-p", "no:cacheprovider", "-p", "mutmut_worker_hits", "-q"]),
        "use_git_change_detection = false",
        "",
    ]
    (copy / project / "setup.cfg").write_text("\n".join(config))
    return copy / project


def _mutant_names(project: Path, module: str) -> list[str]:
    """Every mutant mutmut makes of ``module`` (generation only, no tests), fully qualified."""
    _, _, (path,) = _layout(module)
    code = (
        "import json, sys\n"
        "from mutmut.mutation.file_mutation import mutate_file_contents\n"
        f"m = mutate_file_contents({path!r}, open({path!r}, encoding='utf-8').read())\n"
        "json.dump(list(m.mutant_names), sys.stdout)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=project, check=True, capture_output=True, text=True)
    dotted = path.removeprefix("src/").removesuffix(".py").replace("/", ".")
    return sorted(f"{dotted}.{name}" for name in json.loads(out.stdout))


def _mutmut(project: Path, *args: str, module: str = "", timeout: float | None = None) -> subprocess.CompletedProcess:
    # The copy's scripts/ folder holds the pytest plugin named in the [mutmut] section.
    scripts = next(p / "scripts" for p in (project, *project.parents)
                   if (p / "scripts" / "mutmut_worker_hits.py").is_file())
    path = os.pathsep.join(filter(None, [str(scripts), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, **SINGLE_THREAD_ENV, "PYTHONHASHSEED": "0", "PYTHONPATH": path, **MODULE_ENV.get(module, {})}
    command = ["nice", "-n", "19", sys.executable, "-m", "mutmut", *args]
    with subprocess.Popen(command, cwd=project, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True) as process:
        done = threading.Event()
        if args[:1] == ("run",) and Path("/proc/uptime").is_file():
            threading.Thread(target=_stop_stuck_mutants, args=(process.pid, MUTANT_WALL_SECONDS, done),
                             daemon=True).start()
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            raise
        finally:
            done.set()
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def _stop_stuck_mutants(parent: int, limit: float, done: threading.Event) -> None:
    """Send SIGXCPU to every mutant process of ``parent`` older than ``limit`` wall seconds (Linux).

    mutmut's own timeout counts CPU time, so a mutant blocked in a system call (a FIFO opened
    without O_NONBLOCK, a pool waiting on a worker that no longer dies with its parent) would
    wait forever; mutmut records the signal as a timeout, i.e. killed.
    """
    ticks = os.sysconf("SC_CLK_TCK")
    while not done.wait(10.0):
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rpartition(")")[2].split()  # state ppid ... starttime (20th)
                if int(fields[1]) != parent or uptime - int(fields[19]) / ticks <= limit:
                    continue
                # Only a mutant's process (titled "mutmut: <mutant name>"), never the stats run.
                if b"__mutmut_" in (stat.parent / "cmdline").read_bytes():
                    os.kill(int(stat.parent.name), signal.SIGXCPU)
            except (OSError, ValueError, IndexError):
                continue


def _statuses(project: Path, module: str) -> dict[str, str]:
    from_mutmut = _mutmut(project, "results", "--all", "true").stdout
    statuses = {}
    for line in from_mutmut.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            statuses[name] = status
    return statuses


def _diffs(project: Path, module: str, names: list[str]) -> dict[str, str]:
    """mutmut's diff of each mutant against the original function."""
    if not names:
        return {}
    _, _, (path,) = _layout(module)
    code = (
        "import json, sys\n"
        "from mutmut.mutation.diff_apply import get_diff_for_mutant\n"
        f"names = {names!r}\n"
        f"json.dump({{n: get_diff_for_mutant(n, path={path!r}) for n in names}}, sys.stdout)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=project, check=True, capture_output=True, text=True)
    return {n: "\n".join(line for line in d.splitlines() if line.strip()) for n, d in json.loads(out.stdout).items()}


def _changed_lines(diff: str) -> list[str]:
    """The removed / added code lines of a diff, whitespace-normalised (the key of an equivalent)."""
    return [
        line[0] + " ".join(line[1:].split())
        for line in diff.splitlines()
        if line[:1] in "+-" and not line.startswith(("+++", "---"))
    ]


def _equivalents() -> list[dict]:
    if not EQUIVALENTS_FILE.is_file():
        return []
    return json.loads(EQUIVALENTS_FILE.read_text(encoding="utf-8"))


def _function_of(name: str) -> str:
    """The mutated function of a mutant name (``pkg.mod.x__swing_tables__mutmut_3`` -> ``_swing_tables``)."""
    return name.rpartition("__mutmut_")[0].rpartition(".")[2].removeprefix("x_")


def _explained(module: str, name: str, diff: str, equivalents: list[dict]) -> dict | None:
    """The entry of ``scripts/mutation_equivalents.json`` that explains this mutant, if any.

    An entry names the changed lines of one mutant (``diff``), or, for code
    that only runs at import, a whole ``function`` (kind "import-time").
    """
    changed = _changed_lines(diff)
    for entry in equivalents:
        if entry["module"] != module:
            continue
        if entry.get("function") == _function_of(name) or (
            "diff" in entry and _changed_lines("\n".join(entry["diff"])) == changed
        ):
            return entry
    return None


def _classify(result: dict, equivalents: list[dict]) -> None:
    """Mark the mutants that ``scripts/mutation_equivalents.json`` explains (in place)."""
    for name, entry in result["mutants"].items():
        status = entry.get("mutmut_status", entry["status"])
        entry["status"] = status
        entry.pop("reason", None)
        if "diff" not in entry:
            continue
        explained = _explained(result["module"], name, entry["diff"], equivalents)
        if explained and "function" in explained and status == "survived":
            # A whole-function rule covers mutants no test reached, never a survivor.
            continue
        # "import-time": code that runs only while the module is imported,
        # before mutmut switches a mutant on (mutmut reports "no tests", or stops
        # early and leaves them "not checked" when no test reaches any mutant).
        kind = explained.get("kind", "equivalent") if explained else None
        if (kind == "equivalent" and status == "survived") or (
            kind == "import-time" and status in ("no tests", "survived", "not checked")
        ):
            entry.update(status=kind, reason=explained["reason"])


class StatsRunFailed(RuntimeError):
    """mutmut could not run the module's test selection on the unmutated code."""


def _result_path(workdir: Path, module: str) -> Path:
    return workdir / "results" / (module.replace("/", "__").removesuffix(".py") + ".json")


def run_module(
    module: str, workdir: Path, *, sample: int | None, seed: int, timeout: float | None, rerun_open: bool = False
) -> dict:
    """Mutate one module, run its tests against every (or a sample of) mutant, store the outcome.

    ``rerun_open``: run only the mutants the stored result did not count as
    killed (after tests were added) and merge; killed ones stay killed.
    """
    previous = json.loads(_result_path(workdir, module).read_text()) if rerun_open else None
    project = _prepare(module, workdir)
    names = _mutant_names(project, module)
    chosen = sorted(random.Random(f"{seed}:{module}").sample(names, sample)) if sample and sample < len(names) else names
    if previous is not None:
        if previous["generated"] != len(names):
            raise SystemExit(f"{module}: the code changed since the stored run; run it again in full")
        chosen = [n for n, m in previous["mutants"].items() if m.get("mutmut_status", m["status"]) not in KILLED_STATUSES]
    started = datetime.datetime.now(datetime.timezone.utc)
    try:
        finished = _mutmut(project, "run", "--max-children", "1", *chosen, module=module, timeout=timeout)
        log = finished.stdout[-4000:] + finished.stderr[-4000:]
    except subprocess.TimeoutExpired:
        log = f"mutmut run stopped after {timeout} s; unfinished mutants are reported as not checked"
    if "failed to collect stats" in log:
        # A test of the selection fails on the unmutated code: no mutant ran, keep what is stored.
        raise StatsRunFailed(f"{module}: mutmut's stats run failed (a selected test fails without any mutant):\n"
                             + log[-1500:])
    statuses = _statuses(project, module)
    equivalents = _equivalents()
    result = {"module": module, "generated": len(names), "sampled": len(chosen) < len(names), "seed": seed,
              "started": started.isoformat(timespec="seconds"), "tests": MODULES[module],
              "seconds": round((datetime.datetime.now(datetime.timezone.utc) - started).total_seconds()),
              "mutants": {}, "log_tail": log}
    open_names = [n for n in chosen if statuses.get(n, "not checked") not in KILLED_STATUSES]
    diffs = _diffs(project, module, open_names)
    for name in chosen:
        entry = {"status": statuses.get(name, "not checked"), "mutmut_status": statuses.get(name, "not checked")}
        if name in diffs:
            entry["diff"] = diffs[name]
        result["mutants"][name] = entry
    _classify(result, equivalents)
    if previous is not None:
        merged = previous["mutants"]
        merged.update(result["mutants"])
        result.update(mutants=merged, sampled=previous["sampled"], seed=previous["seed"],
                      started=previous["started"], reruns=previous.get("reruns", []) + [result["started"]])
    out = _result_path(workdir, module)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    return result


def _summary(result: dict) -> dict:
    statuses = [m["status"] for m in result["mutants"].values()]
    killed = sum(s in KILLED_STATUSES for s in statuses)
    equivalent = statuses.count("equivalent")
    import_time = statuses.count("import-time")
    tested = len(statuses) - equivalent - import_time
    return {"mutants": len(statuses), "killed": killed, "equivalent": equivalent, "import_time": import_time,
            "survived": tested - killed, "score": 100.0 * killed / tested if tested else 100.0}


def write_report(results: list[dict], path: Path, command: str) -> None:
    """Markdown report: one table row per module, then every survivor with its diff."""
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [f"# Mutation testing report ({date})", "", f"Command: `{command}`", "",
             "Score = killed / (mutants - equivalent - import-time).  Killed includes timeouts and crashes;",
             "import-time mutants change code that runs only while the module is imported, which mutmut",
             "cannot switch on (their effect is pinned by the tests of the constants they compute).", "",
             "| module | mutants | killed | equivalent | import-time | survived | score | run |",
             "|---|---:|---:|---:|---:|---:|---:|---|"]
    totals = {"mutants": 0, "killed": 0, "equivalent": 0, "import_time": 0, "survived": 0}
    for result in results:
        s = _summary(result)
        for key in totals:
            totals[key] += s[key]
        run = f"sample of {s['mutants']} / {result['generated']} (seed {result['seed']})" if result["sampled"] else "full"
        if result.get("reruns"):
            run += f", open mutants re-run {len(result['reruns'])}x"
        lines.append(f"| {result['module']} | {s['mutants']} | {s['killed']} | {s['equivalent']} | "
                     f"{s['import_time']} | {s['survived']} | {s['score']:.1f} % | {run} |")
    tested = totals["mutants"] - totals["equivalent"] - totals["import_time"]
    score = 100.0 * totals["killed"] / tested if tested else 100.0
    lines.append(f"| **all** | {totals['mutants']} | {totals['killed']} | {totals['equivalent']} | "
                 f"{totals['import_time']} | {totals['survived']} | {score:.1f} % | |")
    for result in results:
        others = {n: m for n, m in result["mutants"].items() if m["status"] not in KILLED_STATUSES}
        if others:
            lines += ["", f"## {result['module']}", ""]
        for name, mutant in others.items():
            reason = f" -- {mutant['reason']}" if "reason" in mutant else ""
            lines += [f"`{name}`: {mutant['status']}{reason}", "", "```diff", mutant.get("diff", ""), "```", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help=f"modules to mutate (default: all of {', '.join(MODULES)})")
    parser.add_argument("--sample", type=int, help="random mutants per module (default: all)")
    parser.add_argument("--seed", type=int, default=16, help="seed of the sample")
    parser.add_argument("--timeout", type=float, help="seconds per module before mutmut is stopped")
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/motionkit-mutation"))
    parser.add_argument("--report", type=Path, help="markdown report (default: <workdir>/mutation_report.md)")
    parser.add_argument("--report-only", action="store_true", help="only rebuild the report from stored results")
    parser.add_argument("--rerun-open", action="store_true",
                        help="re-run only the mutants a stored run did not kill (after adding tests) and merge")
    args = parser.parse_args(argv)
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        parser.error(f"unknown module(s) {unknown}; choose from {list(MODULES)}")
    modules = args.modules or list(MODULES)
    if not args.report_only:
        for module in modules:
            try:
                result = run_module(module, args.workdir, sample=args.sample, seed=args.seed, timeout=args.timeout,
                                    rerun_open=args.rerun_open)
            except StatsRunFailed as error:
                print(error, file=sys.stderr, flush=True)
                continue
            s = _summary(result)
            print(f"{module}: {s['killed']}/{s['mutants'] - s['equivalent']} killed ({s['score']:.1f} %), "
                  f"{s['equivalent']} equivalent, {result['seconds']} s", flush=True)
    stored = sorted((args.workdir / "results").glob("*.json"))
    results = [json.loads(p.read_text()) for p in stored]
    equivalents = _equivalents()
    for result in results:
        _classify(result, equivalents)
    order = {m: i for i, m in enumerate(MODULES)}
    results.sort(key=lambda r: order.get(r["module"], len(order)))
    report = args.report or args.workdir / "mutation_report.md"
    write_report(results, report, "python scripts/mutation.py " + " ".join(argv if argv is not None else sys.argv[1:]))
    print(f"report: {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
