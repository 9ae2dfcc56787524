"""GPU smoke run: a short training of the ``paper`` config and a timed sampling batch.

Builds a synthetic converted folder (``mcm.synthetic``; numpy and scipy only,
no librosa, no network) unless ``--data`` is given, trains the text stage and
then the control stage for a few steps at the paper's sizes and batch sizes,
and times DDIM (and optionally DDPM) sampling of a batch of 196-frame
motions.  Prints one JSON line per phase and writes ``smoke.json``.

    PYTHONPATH=.:models/mcm/src python3 models/mcm/scripts/gpu_smoke.py --out /tmp/smoke
    # CPU dry run of the script itself:
    PYTHONPATH=.:models/mcm/src python3 models/mcm/scripts/gpu_smoke.py --device cpu --config tiny \
        --text-steps 3 --control-steps 2 --batch 4 --sample-batch 2 --ddim-steps 3 --out /tmp/smoke
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import mcm
from mcm.synthetic import make_folder


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _timed_steps(trainer, steps: int, device: str) -> dict:
    trainer.step()  # warm-up (allocations, kernels)
    _sync(device)
    started = time.perf_counter()
    for _ in range(steps):
        trainer.step()
    _sync(device)
    elapsed = time.perf_counter() - started
    return {
        "steps": steps,
        "batch": trainer.batch_size,
        "precision": trainer.config.precision,
        "seconds_per_step": elapsed / max(steps, 1),
        "steps_per_s": steps / max(elapsed, 1e-9),
        "loss_first": trainer.losses[0],
        "loss_last10": float(np.mean(trainer.losses[-10:])),
        "finite": bool(np.all(np.isfinite(trainer.losses))),
    }


def _representation_check(data_dir: Path, device: str) -> dict:
    """motionkit's hml263_to_joints on ``device`` against numpy, and a timed (64, 196) forward + backward."""
    from motionkit.features import hml263_to_joints

    clips = [np.load(path) for path in sorted((data_dir / "new_joint_vecs").glob("*.npy"))[:8]]
    frames = 196
    batch = np.stack([np.resize(clips[i % len(clips)], (frames, 263)) for i in range(64)]).astype(np.float64)
    expected = hml263_to_joints(batch)
    result = {}
    for dtype, tolerance in ((torch.float64, 1e-10), (torch.float32, 1e-5)):
        got = hml263_to_joints(torch.from_numpy(batch).to(device=device, dtype=dtype)).double().cpu().numpy()
        error = float(np.abs(got - expected).max())
        result[f"max_error_{str(dtype)[6:]}"] = error
        result[f"within_{tolerance:g}_{str(dtype)[6:]}"] = error <= tolerance
    features = torch.from_numpy(batch).to(device=device, dtype=torch.float32).requires_grad_()
    times = []
    for _ in range(21):
        _sync(device)
        started = time.perf_counter()
        hml263_to_joints(features).square().sum().backward()
        _sync(device)
        times.append(time.perf_counter() - started)
    result["forward_backward_ms_b64_t196_float32"] = 1e3 * float(np.median(times[1:]))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="converted folder with audio_features/ (default: synthetic)")
    parser.add_argument("--config", default="paper")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--text-encoder", default="hashing", help="hashing (no weights needed) or minilm")
    parser.add_argument("--text-steps", type=int, default=100)
    parser.add_argument("--control-steps", type=int, default=50)
    parser.add_argument("--batch", type=int, help="training batch (default: the config's 160 / 120)")
    parser.add_argument("--sample-batch", type=int, default=32)
    parser.add_argument("--ddim-steps", type=int, default=50)
    parser.add_argument("--ddpm", action="store_true", help="also time 1000-step DDPM sampling")
    parser.add_argument("--autocast-steps", type=int, default=30, help="text-stage steps timed per precision")
    parser.add_argument("--precisions", default="fp32,bf16", help="precisions timed on one GPU")
    parser.add_argument("--out", default=".")
    args = parser.parse_args()

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.backends.cuda.matmul.allow_tf32 = True
    torch.backends.cudnn.allow_tf32 = True
    results = {
        "device": args.device,
        "device_name": torch.cuda.get_device_name(0) if args.device.startswith("cuda") else "cpu",
        "torch": torch.__version__,
        "config": args.config,
    }
    print(json.dumps(results), flush=True)

    config = mcm.load_config(args.config).replace(text_encoder=args.text_encoder, hashing_dim=512)
    if args.batch:
        config = config.replace(batch_size_text=args.batch, batch_size_control=args.batch)
    work = Path(tempfile.mkdtemp(prefix="mcm_smoke_"))
    started = time.perf_counter()
    data_dir = Path(args.data) if args.data else make_folder(
        work / "synthetic", n_clips=48, n_frames=config.max_frames + 20, seed=0, audio_dim=35
    )
    results["data"] = {"dir": str(data_dir), "seconds": time.perf_counter() - started}
    results["representation"] = _representation_check(data_dir, args.device)
    print(json.dumps({"representation": results["representation"]}), flush=True)

    trainer = mcm.make_trainer(data_dir, stage="text", config=config, device=args.device, seed=0)
    results["parameters_main"] = sum(p.numel() for p in trainer.model.parameters())
    results["text_stage"] = _timed_steps(trainer, args.text_steps, args.device)
    if args.device.startswith("cuda"):
        results["text_stage"]["max_memory_gib"] = torch.cuda.max_memory_allocated() / 2**30
    print(json.dumps({"text_stage": results["text_stage"]}), flush=True)
    text_ckpt = trainer.save(work / "text.pt", data_dir=data_dir)
    del trainer
    results["text_stage_by_precision"] = {}
    for precision in args.precisions.split(","):
        timed = mcm.make_trainer(data_dir, stage="text", config=config.replace(precision=precision),
                                 device=args.device, seed=0)
        results["text_stage_by_precision"][precision] = _timed_steps(timed, args.autocast_steps, args.device)
        print(json.dumps({f"text_stage_{precision}": results["text_stage_by_precision"][precision]}), flush=True)
        del timed

    control = mcm.make_trainer(data_dir, stage="control", init_checkpoint=text_ckpt, device=args.device, seed=1)
    results["parameters_control_trainable"] = sum(p.numel() for p in control.model.control_parameters())
    results["control_stage"] = _timed_steps(control, args.control_steps, args.device)
    if args.device.startswith("cuda"):
        results["control_stage"]["max_memory_gib"] = torch.cuda.max_memory_allocated() / 2**30
    print(json.dumps({"control_stage": results["control_stage"]}), flush=True)
    control_ckpt = control.save(work / "control.pt", data_dir=data_dir)
    del control

    loaded = mcm.load_checkpoint(control_ckpt, device=args.device)
    audio = np.load(sorted((data_dir / "audio_features").glob("*.npy"))[0])
    frames = min(loaded.config.max_frames, audio.shape[0])
    captions = ["a person walks fast with big steps"] * args.sample_batch
    sampling = {}
    for name, kwargs in (
        ("ddim_text", dict(sampler="ddim", steps=args.ddim_steps)),
        ("ddim_audio_cfg", dict(sampler="ddim", steps=args.ddim_steps, audio_rows=audio, guidance_text=2.5, guidance_audio=2.0)),
    ) + ((("ddpm_text", dict(sampler="ddpm")),) if args.ddpm else ()):
        # Warm-up: two short DDIM runs with the same conditioning.
        mcm.generate(loaded, captions[:2], frames=frames, device=args.device, **dict(kwargs, sampler="ddim", steps=2))
        _sync(args.device)
        started = time.perf_counter()
        motions = mcm.generate(loaded, captions, frames=frames, device=args.device, seed=0, **kwargs)
        _sync(args.device)
        elapsed = time.perf_counter() - started
        sampling[name] = {
            "batch": len(captions),
            "frames": frames,
            "seconds": elapsed,
            "motions_per_second": len(captions) / elapsed,
            "finite": bool(np.all(np.isfinite(motions))),
        }
        print(json.dumps({name: sampling[name]}), flush=True)
    # Long-form: three windows of music, overlapping windows in-painted at every step.
    # (The synthetic clips are shorter: their audio rows are repeated, which is fine for a timing.)
    long_frames = 3 * loaded.config.max_frames
    long_audio = np.resize(audio, (long_frames, audio.shape[1]))
    _sync(args.device)
    started = time.perf_counter()
    long = mcm.generate(loaded, captions[:4], frames=long_frames, audio_rows=long_audio, steps=args.ddim_steps,
                        device=args.device, seed=0)
    _sync(args.device)
    sampling["ddim_long_3x_window"] = {"batch": len(long), "frames": long_frames,
                                       "seconds": time.perf_counter() - started,
                                       "finite": bool(np.all(np.isfinite(long)))}
    print(json.dumps({"ddim_long_3x_window": sampling["ddim_long_3x_window"]}), flush=True)
    results["sampling"] = sampling
    np.save(out / "sample_000.npy", motions[0])
    (out / "smoke.json").write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps({"wrote": str(out / "smoke.json")}), flush=True)


if __name__ == "__main__":
    main()
