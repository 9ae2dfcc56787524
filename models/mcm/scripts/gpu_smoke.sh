#!/usr/bin/env bash
# GPU smoke run of the MCM package (see gpu_smoke.py): paper config, a few
# training steps of each stage, a timed sampling batch.  Run from the
# repository root on a machine with torch + CUDA; no install needed.
#   bash models/mcm/scripts/gpu_smoke.sh [OUT_DIR] [extra gpu_smoke.py options]
set -euo pipefail
out="${1:-${OUT:-smoke_out}}"
shift || true
export PYTHONPATH="$PWD:$PWD/models/mcm/src${PYTHONPATH:+:$PYTHONPATH}"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
python3 models/mcm/scripts/gpu_smoke.py --out "$out" --text-steps 100 --control-steps 50 --ddpm "$@" 2>&1 | tee "$out.log"
