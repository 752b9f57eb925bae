#!/usr/bin/env bash
# The full evaluation protocol on one model (docs/evaluation.md section 5): every composition of
# config/eval/protocol_v1.json, R = 10, BPE at 10/20/50 sampler steps and the APE-only, RPE-only
# and naive-concatenation ablations at the default 20 steps. It takes many hours on two cores,
# so it is resumable: run the same command again after an interruption and the finished
# replications in RESUME_DIR are reused. Two workers (one core each) take disjoint scenarios;
# a last pass reads every stored replication and writes the table, JSON and jerk plot.
# Usage: scripts/eval-full.sh [MODEL_DIR] [RESUME_DIR] [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
model=${1:-$root/models/default}
dir=${2:-$root/build/eval-full}
build=${3:-$root/build}
motion=$build/runtime/app/motion/motion
[[ -x $motion ]] || { echo "eval-full: $motion not built (scripts/build.sh)" >&2; exit 1; }
[[ -f $build/dataset/READY ]] || { echo "eval-full: no dataset cache in $build/dataset (scripts/test.sh builds it)" >&2; exit 1; }
mkdir -p "$dir"
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
args=(eval --model "$model" --protocol "$root/config/eval/protocol_v1.json"
  --dataset "$build/dataset" --rows bpe/10,bpe/20,bpe/50,ape/20,rpe/20,naive/20
  --reps 10 --resume-dir "$dir" --threads 1)
# Measured per bpe/10 replication: in-distribution 183 s, out-of-distribution ~183 s,
# extrapolation 120 s (32 shorter compositions). Splitting by scenario keeps the two workers off
# each other's files; this split (183 | 303 s) ends sooner than in+out | extrapolation (366 | 120).
nice -n 10 "$motion" "${args[@]}" --scenarios in-distribution \
  >"$dir/worker-a.txt" 2>"$dir/worker-a.log" &
a=$!
nice -n 10 "$motion" "${args[@]}" --scenarios out-of-distribution,extrapolation \
  >"$dir/worker-b.txt" 2>"$dir/worker-b.log" &
b=$!
echo "eval-full: workers $a and $b running; progress: tail -f $dir/worker-a.log $dir/worker-b.log"
status=0
wait "$a" || status=$?
wait "$b" || status=$?
if [[ $status -ne 0 ]]; then
  echo "eval-full: a worker failed (see $dir/worker-*.log); rerun to resume" >&2
  exit "$status"
fi
"$motion" "${args[@]}" --json "$dir/report.json" --plot "$dir/jerk.png" | tee "$dir/report.txt"
