#!/usr/bin/env bash
# The paper's study on a Slurm cluster: one array task per shard, then one merge job.
#
#   sbatch --array=0-16 deploy/slurm-paper.sh            # 17 shards: one unit each
#   sbatch --dependency=afterok:<array job id> --wrap \
#     'rivernav experiment merge runs/shard-* --out runs/paper'
#
# Each task reads its index from SLURM_ARRAY_TASK_ID and the count from
# SLURM_ARRAY_TASK_COUNT (`--shard auto`), writes runs/shard-<index>, and resumes there if
# it is requeued. RIVERNAV_SCALE (default paper) and RIVERNAV_STUDY_SEEDS (default 1) set
# the study; with 3 study seeds there are 51 units (--array=0-50). The rivernav binary
# must be on every node's PATH (a shared file system, or the image of deploy/Containerfile).
# deploy/slurm-local-test.sh runs this on a one-node cluster.
#SBATCH --job-name=rivernav-paper
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --output=runs/slurm-%A_%a.out
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
mkdir -p runs
exec rivernav experiment paper --scale "${RIVERNAV_SCALE:-paper}" \
  --study-seeds "${RIVERNAV_STUDY_SEEDS:-1}" --shard auto \
  --out "runs/shard-${SLURM_ARRAY_TASK_ID}"
