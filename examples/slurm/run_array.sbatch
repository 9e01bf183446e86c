#!/bin/bash
# A Monte Carlo of a world file split over a Slurm job array: one shard per array task, then
# one merge job. Submit with ./examples/slurm/submit.sh WORLD RUNS SHARDS [SEED]; the merged
# outputs are byte-identical to `cl1 run WORLD --runs RUNS --seed SEED`.
#
# Each array task needs the cl1 binary (CL1, default `cl1` on PATH), the world file and its
# plugins on a file system every node sees, and the plan file written once beforehand by
# `cl1 run WORLD --write-plan PLAN` (submit.sh does that on the submitting node).
#
#SBATCH --job-name=cl1-shard
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=cl1-shard-%A_%a.log

set -euo pipefail
: "${WORLD:?set WORLD}" "${RUNS:?set RUNS}" "${SEED:?set SEED}" "${PLAN:?set PLAN}" "${OUT:?set OUT}"
CL1="${CL1:-cl1}"
K=$(( SLURM_ARRAY_TASK_ID + 1 ))
N="${SLURM_ARRAY_TASK_COUNT}"
# One shard: runs k with k mod N = K - 1 (a run's seed depends on k only).
"$CL1" run "$WORLD" --runs "$RUNS" --seed "$SEED" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$K/$N" --plan "$PLAN" --quiet --out "$OUT/shard_$K"
