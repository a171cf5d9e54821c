#!/usr/bin/env bash
# The paper's study on a Slurm cluster: one array task per shard, then one merge job.
#
#   sbatch --array=0-16 deploy/slurm-paper.sh            # 17 shards: one unit each
#   sbatch --dependency=afterok:<array job id> --wrap \
#     'rivernav experiment merge runs/shard-* --out runs/paper'
#
# Each task reads its index from SLURM_ARRAY_TASK_ID and the count from
# SLURM_ARRAY_TASK_COUNT (`--shard auto`), writes runs/shard-<index>, and resumes there if
# it is requeued. The rivernav binary and assets/ must be on every node (a shared file
# system, or a container image).
#SBATCH --job-name=rivernav-paper
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --output=runs/slurm-%A_%a.out
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
mkdir -p runs
exec rivernav experiment paper --scale paper --shard auto \
  --out "runs/shard-${SLURM_ARRAY_TASK_ID}"
