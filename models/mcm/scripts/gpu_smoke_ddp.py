"""DDP part of the GPU smoke run: the paper config's text stage on every GPU, with and without autocast.

Run under torchrun, one process per GPU (``gpu_smoke.sh`` does)::

    PYTHONPATH=.:models/mcm/src torchrun --nproc_per_node=$(nvidia-smi -L | wc -l) \
        models/mcm/scripts/gpu_smoke_ddp.py --out /tmp/smoke
    # CPU dry run of the script itself (gloo, 2 processes):
    PYTHONPATH=.:models/mcm/src torchrun --nproc_per_node=2 models/mcm/scripts/gpu_smoke_ddp.py \
        --device cpu --config tiny --steps 2 --batch 4 --out /tmp/smoke

Every process builds the same seeded synthetic folder (``mcm.synthetic``), joins the
process group through :func:`mcm.train.distributed_context`, and times ``--steps``
optimiser steps at the global batch (default: the config's 160, split over the
processes) for each precision.  Process 0 writes ``OUT/ddp.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import torch

import mcm
from mcm.synthetic import make_folder
from mcm.train import distributed_context


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="paper")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--batch", type=int, help="global batch (default: the config's text batch, 160)")
    parser.add_argument("--precisions", default="fp32,bf16")
    parser.add_argument("--out", default=".")
    args = parser.parse_args()

    distributed, device = distributed_context(args.device)
    rank = int(os.environ.get("RANK", "0"))
    torch.backends.cuda.matmul.allow_tf32 = True
    config = mcm.load_config(args.config).replace(text_encoder="hashing", hashing_dim=512)
    if args.batch:
        config = config.replace(batch_size_text=args.batch)
    data_dir = make_folder(Path(tempfile.mkdtemp(prefix=f"mcm_ddp_{rank}_")) / "synthetic", n_clips=48,
                           n_frames=config.max_frames + 20, seed=0, audio_dim=35)
    results = {"world_size": int(os.environ.get("WORLD_SIZE", "1")), "device": device, "config": args.config,
               "global_batch": config.batch_size_text, "torch": torch.__version__,
               "device_name": torch.cuda.get_device_name() if device.startswith("cuda") else "cpu"}
    for precision in args.precisions.split(","):
        trainer = mcm.make_trainer(data_dir, stage="text", config=config.replace(precision=precision),
                                   device=device, seed=0, distributed=distributed)
        trainer.step()  # warm-up
        _sync(device)
        started = time.perf_counter()
        for _ in range(args.steps):
            trainer.step()
        _sync(device)
        elapsed = time.perf_counter() - started
        results[precision] = {
            "steps": args.steps,
            "steps_per_s": args.steps / elapsed,
            "samples_per_s": args.steps * config.batch_size_text / elapsed,
            "loss_last": trainer.losses[-1],
            "max_memory_gib_rank0": torch.cuda.max_memory_allocated() / 2**30 if device.startswith("cuda") else None,
        }
        if rank == 0:
            print(json.dumps({precision: results[precision]}), flush=True)
        del trainer
    if rank == 0:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "ddp.json").write_text(json.dumps(results, indent=2) + "\n")
        print(json.dumps({"wrote": str(out / "ddp.json")}), flush=True)
    if distributed:
        torch.distributed.destroy_process_group()


if __name__ == "__main__":
    main()
