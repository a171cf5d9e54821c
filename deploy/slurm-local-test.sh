#!/usr/bin/env bash
# A real Slurm run on one machine: starts a single-node cluster (Debian 12's Slurm 22.05
# and munge), submits deploy/slurm-paper.sh as an array job at a small scale, requeues one
# of its tasks while it runs, runs the merge job behind `--dependency=afterok`, and checks
# that the merged report's numbers equal an unsharded run's.
#
#   sudo RIVERNAV_BIN=target/release/rivernav deploy/slurm-local-test.sh [quick|smoke]
#
# It needs root (it installs the packages when missing, writes /etc/slurm/slurm.conf and
# the munge key, and starts munged, slurmctld and slurmd), so it is not part of the test
# command; it stops the daemons it started when it ends. WORK (default: a new temporary
# folder) holds the runs and Slurm's state.
set -euo pipefail

scale="${1:-quick}"
case "$scale" in
  smoke) units=5 ;;
  quick) units=8 ;;
  paper) units=17 ;;
  *) echo "usage: $0 [quick|smoke|paper]" >&2; exit 2 ;;
esac
repo="$(cd "$(dirname "$0")/.." && pwd)"
bin="$(realpath "${RIVERNAV_BIN:-$(command -v rivernav || true)}")"
if [ ! -x "$bin" ]; then
  echo "no rivernav binary: set RIVERNAV_BIN=path/to/rivernav" >&2
  exit 2
fi
if [ "$(id -u)" != 0 ]; then
  echo "run as root: this starts munged, slurmctld and slurmd" >&2
  exit 2
fi
work="${WORK:-$(mktemp -d)}"
mkdir -p "$work/bin" "$work/slurm/state" "$work/slurm/spool"
ln -sf "$bin" "$work/bin/rivernav"
export PATH="$work/bin:$PATH"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
log() { echo "[slurm-local-test] $*"; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  log "installing slurm-wlm and munge"
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge >/dev/null
fi

started=()
cleanup() {
  for pid in "${started[@]}"; do kill "$pid" 2>/dev/null || true; done
}
trap cleanup EXIT

# A one-node cluster on the loopback address.
cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)"
mkdir -p /etc/slurm
cat >/etc/slurm/slurm.conf <<EOF
ClusterName=rivernav-test
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
StateSaveLocation=$work/slurm/state
SlurmdSpoolDir=$work/slurm/spool
SlurmctldPidFile=$work/slurm/slurmctld.pid
SlurmdPidFile=$work/slurm/slurmd.pid
SlurmctldLogFile=$work/slurm/slurmctld.log
SlurmdLogFile=$work/slurm/slurmd.log
ReturnToService=2
JobRequeue=1
MpiDefault=none
NodeName=rivernav1 NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=rivernav1 Default=YES MaxTime=INFINITE State=UP
EOF
if [ ! -s /etc/munge/munge.key ]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key 2>/dev/null || true
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
if ! pgrep -x munged >/dev/null; then
  runuser -u munge -- munged
fi
slurmctld -D -i >"$work/slurm/slurmctld.out" 2>&1 &
started+=($!)
slurmd -D -N rivernav1 >"$work/slurm/slurmd.out" 2>&1 &
started+=($!)
for _ in $(seq 60); do
  sinfo -h -o '%T' 2>/dev/null | grep -qE 'idle|mixed' && break
  sleep 1
done
sinfo -h -o '%T' | grep -qE 'idle|mixed' || { log "the node never came up"; tail "$work"/slurm/*.log >&2; exit 1; }
log "cluster up: $(sinfo -h -o '%P %D %T %c CPUs')"

cd "$work"
mkdir -p runs
# Each task takes all the node's CPUs, so the tasks run one after another.
array=$(sbatch --parsable --array=0-$((units - 1)) --cpus-per-task="$cpus" --mem=4G \
  --export=ALL,RIVERNAV_SCALE="$scale" "$repo/deploy/slurm-paper.sh")
log "array job $array: $units tasks"
merge=$(sbatch --parsable --dependency=afterok:"$array" --cpus-per-task=1 --mem=1G \
  --output=runs/merge-%j.out --wrap "rivernav experiment merge runs/shard-* --out runs/merged")
log "merge job $merge after it (afterok)"

# Requeue task 1 once it is running: it is killed and later starts again in its folder,
# where it resumes.
for _ in $(seq 600); do
  state=$(squeue -h -j "${array}_1" -o '%T' 2>/dev/null || true)
  [ "$state" = RUNNING ] && break
  sleep 1
done
sleep 5
log "requeueing task ${array}_1 (state: ${state:-gone})"
scontrol requeue "${array}_1"

for _ in $(seq 7200); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  sleep 2
done
merged_state=$(scontrol show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
log "merge job: ${merged_state:-finished}"
restarts=$(scontrol show job "${array}_1" 2>/dev/null | sed -n 's/.*Restarts=\([0-9]*\).*/\1/p')
log "task 1 restarts: ${restarts:-unknown}"
test -s runs/merged/report/results.json || { log "no merged report"; cat runs/merge-*.out >&2; exit 1; }

log "the unsharded study, for comparison"
rivernav experiment paper --scale "$scale" --out runs/whole >/dev/null
# Wall-clock figures (processing times, and the claim tested on them) differ between runs.
strip='del(.. | objects | .processing_ms?, .table4?) | (.claims[]? | select(.id == "ridge-slowest-vae-fastest")) |= del(.parts, .grade)'
if command -v jq >/dev/null; then
  if diff <(jq -S "$strip" runs/merged/report/results.json) <(jq -S "$strip" runs/whole/report/results.json) >/dev/null; then
    log "PASS: the merged report's numbers equal the unsharded run's ($work/runs)"
  else
    log "FAIL: the merged and unsharded reports differ"
    exit 1
  fi
else
  log "jq is missing: compare runs/merged/report/results.json and runs/whole/report/results.json by hand"
  exit 1
fi
