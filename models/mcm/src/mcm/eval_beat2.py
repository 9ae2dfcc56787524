"""``mcm eval beat2``: full-length co-speech motions for BEAT2 test clips, scored on the BEAT2 / EMAGE protocol.

For every clip of the chosen splits of a converted BEAT2 folder
(``motionkit convert beat``), a motion as long as the clip is generated from
the clip's speech rows (``audio_features/{id}.npy``, 20 FPS) and a caption
(the clip's transcript, a fixed one, or none), with :mod:`mcm.longform`'s
overlapping windows, exactly as ``mcm eval aist`` does for dances.  The
samples are ``(T, 263)`` features at 20 FPS; they are scored with
:func:`motionkit.evaluation.speech.evaluate_speech` (decoded to 22 joints and
resampled to BEAT2's 30 FPS, time-aligned linear interpolation):

- **BC** against the onsets of the clip's 16 kHz speech (``audio_dir``, the
  BEAT2 ``wave16k/`` folder: the converted folder keeps only the feature rows);
- **L1div** over the 22 joints (the published numbers sum 55 SMPL-X joints:
  not comparable, ``evaluation_info`` says so);
- **SRGR** against the folder's ``new_joints`` when BEAT ``sem`` labels are given.

FGD and the face metrics need SMPL-X rotations, jaw poses and expressions,
which a 263-d HumanML3D-format model does not produce; they are listed under
``skipped``.  Every metric is the mean, std and 95 % half-width over
``replications`` generations (seeds ``seed, seed + 1, ...``).
"""

from __future__ import annotations

from pathlib import Path

from .eval_aist import _generate_all, interval, split_clips

#: What a 263-d model can be scored with on BEAT2 (FGD and the face metrics need SMPL-X output).
METRICS = ("bc", "l1div", "srgr")
NOT_SCORED = {"fgd": "needs SMPL-X rotations (55 joints x 6D); the model writes HumanML3D 263-d features",
              "face_mse": "needs jaw poses and expressions; the model writes body motion only",
              "face_lvd": "needs jaw poses and expressions; the model writes body motion only"}


def _metrics(audio_dir, semantic_dir) -> tuple[list, dict]:
    chosen, skipped = ["l1div"], dict(NOT_SCORED)
    if audio_dir is not None:
        chosen.insert(0, "bc")
    else:
        skipped["bc"] = "no speech folder (--audio BEAT2/wave16k)"
    if semantic_dir is not None:
        chosen.append("srgr")
    else:
        skipped["srgr"] = "no semantic labels (--semantic BEAT2/sem)"
    return chosen, skipped


def run_eval_beat2(data_dir, out_dir, sampler, *, audio_dir=None, semantic_dir=None, mean_velocity=None,
                   splits=("test",), caption: str | None = None, replications: int = 1, seed: int = 0,
                   fixes=(), provenance: dict | None = None) -> dict:
    """Generate and score every clip of ``splits``; writes ``out_dir/eval_beat2.json``.

    Parameters
    ----------
    data_dir : path
        Converted BEAT2 folder (``new_joint_vecs/``, ``new_joints/``, ``audio_features/``, split lists).
    out_dir : path
        Receives ``rep_{r:02d}/{id}.npy`` samples and ``eval_beat2.json``.
    sampler : callable
        ``sampler(clip, audio_rows, caption, frames, seed) -> (frames, 263)`` (:mod:`mcm.eval_aist`).
    audio_dir : path, optional
        ``{id}.wav`` speech (BEAT2 ``wave16k/``), for BC.
    semantic_dir : path, optional
        BEAT ``sem`` labels ``{id}.txt``, for SRGR.
    mean_velocity : path, optional
        ``mean_vel_smplxflame_30.npy``: BC's speed scale (else the first clip's largest speed, as the reference).
    splits, caption, replications, seed
        As ``mcm eval aist``.
    fixes : sequence of str
        :data:`motionkit.evaluation.speech_protocol.SPEECH_FIXES` to apply.
    provenance : dict, optional
        Merged into the JSON.
    """
    import motionkit
    from motionkit import ParameterError
    from motionkit.evaluation.speech import evaluate_speech
    from motionkit.io import save_json

    if int(replications) < 1:
        raise ParameterError(f"replications must be >= 1, got {replications}")
    out_dir, clips = Path(out_dir), split_clips(data_dir, splits)
    metrics, skipped = _metrics(audio_dir, semantic_dir)
    runs = []
    for replication in range(int(replications)):
        folder = out_dir / f"rep_{replication:02d}"
        records = _generate_all(data_dir, clips, sampler, caption, seed + replication, folder)
        result = evaluate_speech(folder, gt_dir=data_dir, audio_dir=audio_dir, semantic_dir=semantic_dir,
                                 mean_velocity=mean_velocity, metrics=metrics, split="+".join(splits), fps=20,
                                 fixes=fixes)
        runs.append({"seed": seed + replication, "samples": str(folder), "clips": records,
                     "summary": result["summary"], "per_sequence": result["per_sequence"]})
    report = {"protocol": "beat2 (EMAGE evaluation_fn, 30 FPS)", "splits": list(splits), "clips": clips,
              "seed": int(seed), "replications": int(replications),
              "metrics": {name: interval([run["summary"][name] for run in runs]) for name in metrics},
              "skipped": [f"{name}: {why}" for name, why in skipped.items()],
              "evaluation_info": result["info"], "runs": runs, "motionkit_version": motionkit.__version__,
              **(provenance or {})}
    save_json(out_dir / "eval_beat2.json", report)
    return report
