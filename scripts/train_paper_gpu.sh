#!/usr/bin/env bash
# The GPU recipe: trains the `paper` preset (DARE's 12.5 M-parameter architecture, planner-
# conditioned: PCDP) on CUDA with torchrun, one process per GPU (DistributedDataParallel, nccl),
# bfloat16 autocast. Generates the demonstrations first when DEMOS holds none.
#
#   scripts/train_paper_gpu.sh                       # 1 GPU, 1000 episodes per planner
#   GPUS=8 PLANNERS=ground_truth OUT=models/dare-paper.safetensors scripts/train_paper_gpu.sh
#
# Settings (environment): DEMOS (folder, default data/demos-pcdp), OUT (checkpoint, default
# models/pcdp-paper.safetensors), PLANNERS (all | ground_truth), GPUS (processes, default 1),
# STEPS (default the preset's 100,000), BATCH (global batch, default the preset's 128), DEVICE
# (cuda; cpu only to test the recipe), AMP (bf16 on cuda, else none), MAPS (default ../shared/maps/dare-train), EPISODES (per
# planner, default 1000). Run it again to resume from OUT.state.
set -euo pipefail
DEMOS=${DEMOS:-data/demos-pcdp}
OUT=${OUT:-models/pcdp-paper.safetensors}
PLANNERS=${PLANNERS:-all}
GPUS=${GPUS:-1}
DEVICE=${DEVICE:-cuda}
MAPS=${MAPS:-../shared/maps/dare-train}
EPISODES=${EPISODES:-1000}
AMP=${AMP:-$([ "$DEVICE" = cuda ] && echo bf16 || echo none)}

if [ -z "$(ls "$DEMOS"/*.mcap 2>/dev/null)" ]; then
  demo_planners=all
  [ "$PLANNERS" = ground_truth ] && demo_planners=ground_truth
  pcdp-demos --maps "$MAPS" --map-count 3900 --planners "$demo_planners" \
    --episodes-per-planner "$EPISODES" --out "$DEMOS" --resume
fi

args=(--demos "$DEMOS" --preset paper --planners "$PLANNERS" --out "$OUT" --device "$DEVICE")
[ "$AMP" != none ] && args+=(--amp "$AMP")
[ -n "${STEPS:-}" ] && args+=(--steps "$STEPS")
[ -n "${BATCH:-}" ] && args+=(--batch-size "$BATCH")
exec torchrun --standalone --nproc-per-node "$GPUS" -m pcdp.cli.train "${args[@]}"
