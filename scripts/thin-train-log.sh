#!/usr/bin/env bash
# Prints a training log with its progress lines thinned: every line that is not a progress
# line ("step N/M ...": validation, checkpoints, the command, notes) is kept, and of the
# progress lines those at every EVERY-th step (default 500) and the last one before any other
# line or the end. For the logs appended to models/*_train_log.txt.
#   bash scripts/thin-train-log.sh RUN/train.log [EVERY] >> models/tokenizer_train_log.txt
set -euo pipefail
[ $# -ge 1 ] && [ $# -le 2 ] || { echo "usage: thin-train-log.sh LOG [EVERY]" >&2; exit 2; }
[ -r "$1" ] || { echo "thin-train-log: $1: no such readable file" >&2; exit 1; }
every=${2:-500}
[[ "$every" =~ ^[1-9][0-9]*$ ]] || { echo "thin-train-log: EVERY must be a positive whole number, not '$every'" >&2; exit 2; }
awk -v every="$every" '
  /^step [0-9]+\// {
    split($2, s, "/")
    if (s[1] % every == 0) { print; held = "" } else held = $0
    next
  }
  { if (held != "") print held; held = ""; print }
  END { if (held != "") print held }
' "$1"
