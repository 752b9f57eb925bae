#!/usr/bin/env bash
# The full evaluation protocol on one model (docs/evaluation.md section 5): every composition of
# config/eval/protocol_v1.json, R = 10, BPE at 10/20/50 sampler steps and the APE-only, RPE-only
# and naive-concatenation ablations at the bundle's 20 steps. About 13 core-hours on this
# machine class, more than one sitting, so it is resumable and keeps its replications in the
# repository (bench/results/eval-full, a few KB each): rerun the same command on any machine and
# the finished replications are reused; commit them so the next sitting goes on from there.
#
# Work is split into (row, scenario) jobs, run JOBS at a time (one core each), cheapest-first
# rows in the order the report needs them: the default bpe/20 and its ablations, then the
# other step counts. The last pass tabulates whatever is stored (--stored-only: an unfinished
# row names how many of the 10 replications it has) into report.txt, report.json and jerk.png.
#
# Usage: scripts/eval-full.sh [--report] [MODEL_DIR] [RESUME_DIR] [BUILD_DIR]
#   --report   only tabulate what is stored (generates nothing; a few minutes)
#   JOBS=N     parallel jobs (default: the number of cores)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
report_only=0
if [[ "${1:-}" == "--report" ]]; then
  report_only=1
  shift
fi
model=${1:-$root/models/default}
dir=${2:-$root/bench/results/eval-full}
build=${3:-$root/build}
# MOTION=path runs another build of the tool (e.g. a copy, so rebuilding meanwhile cannot
# change the binary under a run that lasts hours).
motion=${MOTION:-$build/runtime/app/motion/motion}
[[ -x $motion ]] || { echo "eval-full: $motion not built (scripts/build.sh)" >&2; exit 1; }
[[ -f $build/dataset/READY ]] || { echo "eval-full: no dataset cache in $build/dataset (scripts/test.sh builds it)" >&2; exit 1; }
mkdir -p "$dir/logs"
export OMP_WAIT_POLICY=PASSIVE OPENBLAS_NUM_THREADS=1
rows=(bpe/20 ape/20 rpe/20 naive/20 bpe/10 bpe/50)
scenarios=(in-distribution out-of-distribution extrapolation)
protocol=$root/config/eval/protocol_v1.json

# One (row, scenario) job; its replications land in $dir as they finish.
run_job() {
  local row=$1 scen=$2
  local tag=${row/\//-}-$scen
  if nice -n 10 "$motion" eval --model "$model" --protocol "$protocol" --dataset "$build/dataset" \
    --reps 10 --resume-dir "$dir" --threads 1 --rows "$row" --scenarios "$scen" \
    >"$dir/logs/$tag.txt" 2>"$dir/logs/$tag.log"; then
    echo "eval-full: $row $scen done"
  else
    echo "eval-full: $row $scen failed (see $dir/logs/$tag.log); rerun to resume" >&2
    return 1
  fi
}

status=0
if [[ $report_only -eq 0 ]]; then
  # Measured per replication at 10 steps: in- and out-of-distribution ~183 s each,
  # extrapolation ~120 s (shorter compositions); the time grows with the steps.
  jobs=()
  for r in "${rows[@]}"; do
    for s in "${scenarios[@]}"; do jobs+=("$r $s"); done
  done
  trap 'echo "eval-full: interrupted; finished replications are kept in $dir" >&2; kill 0' INT TERM
  echo "eval-full: ${#jobs[@]} jobs, ${JOBS:-$(nproc)} at a time; progress: tail -f $dir/logs/*.log"
  export motion model protocol build dir
  export -f run_job
  printf '%s\n' "${jobs[@]}" | xargs -P "${JOBS:-$(nproc)}" -L 1 bash -c 'run_job "$@"' _ ||
    status=$?
fi
"$motion" eval --model "$model" --protocol "$protocol" --dataset "$build/dataset" --reps 10 \
  --resume-dir "$dir" --threads 1 --rows "$(IFS=,; echo "${rows[*]}")" --stored-only \
  --json "$dir/report.json" --plot "$dir/jerk.png" 2>"$dir/logs/report.log" | tee "$dir/report.txt"
exit "$status"
