#!/bin/bash
#SBATCH --job-name=fsmc-batch
#SBATCH --cpus-per-task=1
# tools/batch.sbatch: one slice of an fsmc-batch campaign per task of a Slurm array job.
#
#   sbatch --array=1-N [--cpus-per-task=C] [--output='logs/%A_%a.log'] \
#          tools/batch.sbatch FSMC_BATCH OUT [fsmc-batch options: grid, --config, ...]
#
# Task K of N runs `FSMC_BATCH OPTIONS --shard K/N --out OUT/partK --threads C --progress always`
# (C: --cpus-per-task, 1 unless given; the same binary and the same options on every node, so
# FSMC_BATCH and OUT must be on a file system the nodes share; the --output folder must exist,
# Slurm does not create it). Once the array has finished
# (sbatch --wait, or --dependency=afterok:JOBID): fsmc-batch --merge OUT/part* --out DIR gives the
# campaign's runs.csv, summary.csv and summary.md, byte for byte those of one unsharded run.
# The slurm test (tests/slurm/campaign.sh) and tools/compare --slurm submit this script.
set -euo pipefail

if (($# < 2)); then
  echo "tools/batch.sbatch: error: usage: sbatch --array=1-N tools/batch.sbatch FSMC_BATCH OUT [fsmc-batch options...]" >&2
  exit 2
fi
if [[ -z ${SLURM_ARRAY_TASK_ID:-} || -z ${SLURM_ARRAY_TASK_COUNT:-} ]]; then
  echo "tools/batch.sbatch: error: not a task of a Slurm array job (submit it with sbatch --array=1-N)" >&2
  exit 2
fi
batch=$1 out=$2
shift 2
k=$SLURM_ARRAY_TASK_ID n=$SLURM_ARRAY_TASK_COUNT
# --array=1-N only: task IDs 1..N are the slices 1..N.
if ((k < 1 || k > n)); then
  echo "tools/batch.sbatch: error: array task $k of $n: submit with --array=1-$n" >&2
  exit 2
fi
echo "tools/batch.sbatch: slice $k/$n of job ${SLURM_ARRAY_JOB_ID:-?} (task job ${SLURM_JOB_ID:-?}) on ${SLURMD_NODENAME:-$(hostname)}"
exec "$batch" "$@" --threads "${SLURM_CPUS_PER_TASK:-1}" --progress always \
  --shard "$k/$n" --out "$out/part$k"
