#!/usr/bin/env bash
# GPU smoke run of the MCM package (see gpu_smoke.py): paper config, a few
# training steps of each stage, a timed sampling batch, then a DDP run over all
# GPUs (gpu_smoke_ddp.py) timing steps/s with and without bf16 autocast.  Run from the
# repository root on a machine with torch + CUDA; no install needed.
#   bash models/mcm/scripts/gpu_smoke.sh [OUT_DIR] [extra gpu_smoke.py options]
set -euo pipefail
out="${1:-${OUT:-smoke_out}}"
shift || true
export PYTHONPATH="$PWD:$PWD/models/mcm/src${PYTHONPATH:+:$PYTHONPATH}"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
python3 models/mcm/scripts/gpu_smoke.py --out "$out" --text-steps 100 --control-steps 50 --ddpm "$@" 2>&1 | tee "$out.log"
# DDP: one process per GPU, the paper config's text stage with and without autocast (OUT/ddp.json).
gpus="$(nvidia-smi -L 2>/dev/null | wc -l)"
gpus="${gpus:-1}"; [ "$gpus" -ge 1 ] || gpus=1
python3 -m torch.distributed.run --standalone --nproc_per_node="$gpus" models/mcm/scripts/gpu_smoke_ddp.py \
    --out "$out" --steps 30 --precisions fp32,bf16 2>&1 | tee -a "$out.log"
