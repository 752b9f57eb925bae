#!/usr/bin/env bash
# Joints of every real clip labelled ACTION (all splits: the reference range of a measure),
# concatenated into OUT.npy; prints their --boundaries list. Shared by action_rate.sh and
# composition_rate.sh so both compare against the same clips.
# Usage: bench/model/real_clips.sh MOTION_BIN DATASET_DIR ACTION OUT.npy
set -euo pipefail
MOTION=$1 DATA=$2 ACTION=$3 OUT=$4
clips=$(awk -F'\t' -v c="$ACTION" 'NR > 1 && $2 == c { print $1 }' "$DATA/clips.tsv" | sort -u |
        paste -sd, -)
if [[ -z "$clips" ]]; then
  echo "real_clips: no real clips labelled '$ACTION' in $DATA/clips.tsv" >&2
  exit 1
fi
"$MOTION" eval export-clips --dataset "$DATA" --clips "$clips" --out "$OUT" |
  sed -n 's/^--boundaries \([0-9,]*\).*/\1/p'
