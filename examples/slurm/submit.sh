#!/bin/bash
# ./examples/slurm/submit.sh WORLD RUNS SHARDS [SEED] [OUT]: plans once here, submits one
# array task per shard (run_array.sbatch) and a merge job that waits for all of them.
set -euo pipefail
WORLD=$(realpath "$1"); RUNS=$2; SHARDS=$3; SEED=${4:-0}; OUT=$(realpath -m "${5:-out/slurm}")
CL1="${CL1:-cl1}"
mkdir -p "$OUT"
PLAN="$OUT/plan.json"
# The certify and plan stages, computed once; every shard tracks these plans.
"$CL1" run "$WORLD" --runs "$RUNS" --seed "$SEED" --write-plan "$PLAN" --quiet
here=$(dirname "$(realpath "$0")")
array=$(sbatch --parsable --array=0-$(( SHARDS - 1 )) \
  --export=ALL,WORLD="$WORLD",RUNS="$RUNS",SEED="$SEED",PLAN="$PLAN",OUT="$OUT",CL1="$CL1" \
  "$here/run_array.sbatch")
dirs=$(for k in $(seq 1 "$SHARDS"); do printf '%s ' "$OUT/shard_$k"; done)
sbatch --dependency=afterok:"$array" --job-name=cl1-merge --output="$OUT/merge.log" \
  --wrap="$CL1 merge $dirs --world $WORLD --out $OUT/merged"
echo "submitted array $array ($SHARDS shards) and its merge; results in $OUT/merged"
