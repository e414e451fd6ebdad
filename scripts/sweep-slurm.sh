#!/usr/bin/env bash
# A freefloat sweep on a Slurm cluster: a job array of N tasks, task K running
# `freefloat sweep ... --shard K/N` (K = $SLURM_ARRAY_TASK_ID, 1..N), then one merge job,
# started when every task has ended, that joins the N parts into the CSV and the plots the
# unsharded sweep writes, byte for byte (`freefloat sweep --merge`).
#
#   scripts/sweep-slurm.sh N SCENARIO [sweep options...]
#   scripts/sweep-slurm.sh 16 validation/scenarios/ro.toml --vary engine.substeps=33:330:10 \
#       --random-initial 100 --seed 1
#
# Run it from the folder the tasks should run in (the scenario's path is read there, by each
# task and again by the merge, which refuses parts whose scenario changed meanwhile). The
# options are those of `freefloat sweep` except --shard, --out, --csv and --threads: each task
# uses the cores Slurm gives it (`#SBATCH --cpus-per-task` in SBATCH_ARGS).
#
# Environment:
#   FREEFLOAT    the binary (default ./target/release/freefloat; the same build for every task
#                and the merge: a part of another build is refused)
#   OUT          folder of the merged CSV and plots (default logs); the parts go to OUT/parts-JOB
#   SBATCH_ARGS  more sbatch options for every job, e.g. "--partition=short --time=02:00:00"
#
# The merge depends on the array with `afterany`, not `afterok`: a task whose variants failed
# still writes its part (the errors are in its status column) and exits 1, and the merge is
# what checks that every part is there and whole; it refuses, writing nothing, when one is
# missing (a task that crashed or was cancelled). The job ids are printed.
set -euo pipefail

if [ "${1:-}" = "--task" ]; then
  # One array task: shard $SLURM_ARRAY_TASK_ID of N.
  shift
  n="$1" parts="$2" freefloat="$3"
  shift 3
  exec "$freefloat" sweep "$@" --shard "${SLURM_ARRAY_TASK_ID:?not inside a Slurm array task}/$n" \
    --out "$parts" --no-plots
fi
if [ "${1:-}" = "--merge" ]; then
  # The merge job: every part of the parts folder (no other file is there).
  shift
  n="$1" parts="$2" freefloat="$3" out="$4"
  shopt -s nullglob
  files=("$parts"/*.sweep.part-*-of-"$n".csv)
  if [ "${#files[@]}" -eq 0 ]; then
    echo "sweep-slurm.sh: no part in $parts: every task failed before writing (see their logs)" >&2
    exit 1
  fi
  exec "$freefloat" sweep --merge "${files[@]}" --out "$out"
fi

if [ "$#" -lt 2 ] || ! [[ "$1" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 N SCENARIO [freefloat sweep options...]   (N: the number of array tasks)" >&2
  exit 2
fi
n="$1"
shift
for a in "$@"; do
  case "$a" in
    --shard | --shard=* | --out | --out=* | --csv | --csv=* | --threads | --threads=*)
      echo "sweep-slurm.sh: $a is set by the script (see its header)" >&2
      exit 2
      ;;
  esac
done
freefloat="${FREEFLOAT:-./target/release/freefloat}"
if [ ! -x "$freefloat" ]; then
  echo "sweep-slurm.sh: $freefloat is not an executable (build it: cargo build --release)" >&2
  exit 1
fi
freefloat="$(cd "$(dirname "$freefloat")" && pwd)/$(basename "$freefloat")"
out="${OUT:-logs}"
script="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")"
mkdir -p "$out"
stamp="$(date +%Y%m%d-%H%M%S)-$$"
parts="$out/parts-$stamp"
mkdir -p "$parts"
# shellcheck disable=SC2086 # SBATCH_ARGS is a list of options, split on purpose.
array=$(sbatch --parsable --array="1-$n" --job-name=freefloat-sweep \
  --output="$parts/task-%a.log" ${SBATCH_ARGS:-} \
  "$script" --task "$n" "$parts" "$freefloat" "$@")
array="${array%%;*}"
# shellcheck disable=SC2086
merge=$(sbatch --parsable --dependency="afterany:$array" --job-name=freefloat-merge \
  --output="$parts/merge.log" ${SBATCH_ARGS:-} \
  "$script" --merge "$n" "$parts" "$freefloat" "$out")
echo "array job $array: $n shards into $parts"
echo "merge job ${merge%%;*}: when they have ended, $out/<scenario>.sweep.csv and the plots"
