#!/usr/bin/env bash
# Submits a sharded fmloc map build to Slurm: an array of TASKS map-build.sbatch tasks (one shard
# each, into MAP.parts/), then a job that merges the parts into MAP once every task succeeded
# (--dependency=afterok:ARRAY). Prints the two job ids. Options before MODEL are this script's,
# those after MAP go to every fmloc map build.
#   --tasks N        shards, one array task each (default 4)
#   --cpus C         --cpus-per-task of each task, its --threads (default 4)
#   --mem M          memory per task, as sbatch takes it (default: from the model's size, twice its
#                    files plus 1 GB: the weights, their packed copy and a batch's activations)
#   --sbatch-arg A   passed to both sbatch calls (repeatable): --partition=..., --time=..., --account=...
#   --wait           return when the merge job ends, with its exit status
# FMLOC names the fmloc executable the jobs run (default: fmloc on PATH); like the model, the
# sequence and MAP, it must be at the same path on every node.
# usage: submit-map-build.sh [options] MODEL SEQUENCE MAP [map build options]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tasks=4 cpus=4 mem="" wait=() extra=()
while [ $# -gt 0 ]; do
  case $1 in
    --tasks) tasks=$2; shift 2 ;;
    --cpus) cpus=$2; shift 2 ;;
    --mem) mem=$2; shift 2 ;;
    --sbatch-arg) extra+=("$2"); shift 2 ;;
    --wait) wait=(--wait); shift ;;
    --) shift; break ;;
    -*) echo "submit-map-build.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
[ $# -ge 3 ] || { echo "usage: $0 [--tasks N] [--cpus C] [--mem M] [--sbatch-arg A]... [--wait] MODEL SEQUENCE MAP [map build options]" >&2; exit 2; }
model=$1 sequence=$2 map=$3
shift 3
case $tasks in '' | *[!0-9]* | 0) echo "submit-map-build.sh: --tasks must be a positive number" >&2; exit 2 ;; esac
fmloc=${FMLOC:-fmloc}
if [ -z "$mem" ]; then
  # A model id from the hub or synthetic:... has no folder here: 2 GB then.
  bytes=$( { [ -d "$model" ] && du -sbL "$model" | cut -f1; } || echo $((512 << 20)))
  mem="$(((2 * bytes >> 20) + 1024))M"
fi
parts="$map.parts"
mkdir -p "$parts"
map=$(cd "$(dirname "$map")" && pwd)/$(basename "$map")
parts=$(cd "$parts" && pwd)

array=$(sbatch --parsable "${extra[@]}" --array="0-$((tasks - 1))" --cpus-per-task="$cpus" --mem="$mem" \
  --output="$parts/build-%A_%a.out" "$here/map-build.sbatch" "$model" "$sequence" "$parts" "$@")
array=${array%%;*}  # "ID;CLUSTER" on a federation
# The merge reads every part the array wrote; its script is written here, with the paths quoted.
merge_script="#!/usr/bin/env bash
set -euo pipefail
exec $(printf '%q' "$fmloc") map merge --out $(printf '%q' "$map") $(printf '%q' "$parts")/part-*.sqlite"
echo "submit-map-build.sh: array job $array ($tasks tasks, --cpus-per-task=$cpus --mem=$mem)" >&2
echo "$array"
merge=$(printf '%s\n' "$merge_script" | sbatch --parsable "${extra[@]}" "${wait[@]}" --job-name=fmloc-map-merge \
  --dependency="afterok:$array" --kill-on-invalid-dep=yes --output="$parts/merge-%j.out")
echo "submit-map-build.sh: merge job ${merge%%;*}, after the array succeeds; it writes $map" >&2
echo "${merge%%;*}"
