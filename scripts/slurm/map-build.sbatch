#!/usr/bin/env bash
# One task of a sharded fmloc map build: an array job whose task describes its shard of the
# sequence (fmloc map build --shard auto: K and N from SLURM_ARRAY_TASK_*) into PARTS/part-ID.sqlite.
# Submit it with scripts/slurm/submit-map-build.sh, which sizes the array and the tasks and queues
# the merge; by hand:
#   sbatch --array=0-N-1 --cpus-per-task=C --mem=M map-build.sbatch MODEL SEQUENCE PARTS [map build options]
# The model, the sequence and PARTS must be on storage every node sees at the same path. A task
# that failed or was killed resumes where it stopped when it runs again with the same array
# (scontrol requeue JOB_TASK, or the whole array again: finished parts are only checked).
# FMLOC names the fmloc executable (default: fmloc on PATH).
#SBATCH --job-name=fmloc-map-build
#SBATCH --output=fmloc-map-build-%A_%a.out
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: sbatch --array=0-N-1 $0 MODEL SEQUENCE PARTS [map build options]" >&2; exit 2; }
model=$1 sequence=$2 parts=$3
shift 3
exec "${FMLOC:-fmloc}" map build --model "$model" --sequence "$sequence" \
  --out "$parts/part-${SLURM_ARRAY_TASK_ID:?not a Slurm array task}.sqlite" --shard auto \
  --threads "${SLURM_CPUS_PER_TASK:-0}" "$@"
