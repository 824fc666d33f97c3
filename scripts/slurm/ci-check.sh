#!/usr/bin/env bash
# CI's Slurm stage: a real single-node Slurm on this machine, started and stopped here: munged with
# a key of its own, a generated slurm.conf for one node with this machine's CPUs (slurmd -C), and
# slurmctld and slurmd on loopback, all under a temporary folder (nothing in /etc, /run or
# /var). It runs submit-map-build.sh over the test photos with 4 array tasks, waits for the merge
# job and compares the merged map's export with one build's. The jobs and the daemons it started
# are stopped on every exit path.
# usage: scripts/slurm/ci-check.sh FMLOC   (the fmloc executable the jobs run); as root
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: $0 FMLOC" >&2; exit 2; }
# slurmd needs the cgroup file system, even with task/none. A chroot whose /sys is bound without
# what is mounted below it (fresh-debian's) has none: there the check runs again in a mount
# namespace of its own, with the machine's cgroup hierarchies (as PID 1 has them) mounted again.
if ! mountpoint -q /sys/fs/cgroup && [ -z "${FMLOC_SLURM_CGROUPS:-}" ]; then
  exec env FMLOC_SLURM_CGROUPS=mounted unshare --mount --propagation unchanged bash "$0" "$@"
fi
if [ "${FMLOC_SLURM_CGROUPS:-}" = mounted ]; then
  mount --make-rprivate /sys
  # PID 1's cgroup file systems: type, folder below /sys/fs/cgroup ("." for itself), options.
  hierarchies=$(awk '{ split($0, halves, " - "); split(halves[2], fs, " "); dir = substr($5, 16) }
                     $5 ~ "^/sys/fs/cgroup" && fs[1] ~ "^cgroup2?$" { print fs[1], (dir == "" ? "." : dir), fs[3] }' \
                  /proc/1/mountinfo)
  # cgroup v2 is /sys/fs/cgroup itself; v1's hierarchies are folders of a tmpfs there.
  grep -q '^cgroup2 \. ' <<<"$hierarchies" || mount -t tmpfs -o mode=755 cgroup /sys/fs/cgroup
  while read -r type dir options; do
    mkdir -p "/sys/fs/cgroup/$dir"
    mount -t "$type" -o "$options" "$type" "/sys/fs/cgroup/$dir"
  done <<<"$hierarchies"
fi
fmloc=$(realpath "$1")
repo=$(cd "$(dirname "$0")/../.." && pwd)
clip=${FMLOC_SHARED_DIR:-$repo/../shared}/testdata/clip
work=$(mktemp -d /tmp/fmloc-slurm.XXXXXX)
chmod 755 "$work"  # munged checks the folders above its files
export SLURM_CONF=$work/slurm.conf
daemons=()
ok=0

cleanup() {
  set +e
  if [ -e "$work/slurmctld.pid" ]; then
    # Every job of this controller (its own cluster, nobody else's) is one of this check's.
    scancel --user="$(id -un)" 2>/dev/null
    for _ in $(seq 50); do [ -z "$(squeue --noheader 2>/dev/null)" ] && break; sleep 0.2; done
  fi
  for pid in "${daemons[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${daemons[@]}"; do wait "$pid" 2>/dev/null; done
  # A job step whose slurmd went first (it could not be reached) carries this check's SLURM_CONF.
  for environ in /proc/[0-9]*/environ; do
    if { tr '\0' '\n' <"$environ"; } 2>/dev/null | grep -qx "SLURM_CONF=$SLURM_CONF"; then
      pid=${environ#/proc/}
      kill -KILL "${pid%/environ}" 2>/dev/null
    fi
  done
  if [ $ok = 0 ]; then
    for log in "$work"/*.log "$work"/map.sqlite.parts/*.out; do
      [ -f "$log" ] && { echo "== $log"; tail -n 30 "$log"; }
    done >&2
  fi
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

# A port nothing listens on, for each daemon.
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

mungekey --create --keyfile="$work/munge.key"
# Each daemon in a session of its own: a signal to this script's process group (timeout's, Ctrl-C)
# reaches this script, whose trap then cancels the jobs while the daemons still run, and stops them.
setsid munged --foreground --key-file="$work/munge.key" --socket="$work/munge.socket" --pid-file="$work/munged.pid" \
  --log-file="$work/munged.log" --seed-file="$work/munged.seed" 2>>"$work/munged.log" &
daemons+=($!)

host=$(hostname -s)
node=$(slurmd -C | head -n 1)  # NodeName=HOST CPUs=... RealMemory=... as slurmd sees the machine
cat >"$SLURM_CONF" <<CONF
ClusterName=fmloc-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
MinJobAge=600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=10 State=UP
CONF
mkdir -p "$work/state" "$work/spool"
for _ in $(seq 50); do [ -S "$work/munge.socket" ] && break; sleep 0.1; done
setsid slurmctld -D -i 2>>"$work/slurmctld.log" &
daemons+=($!)
setsid slurmd -D 2>>"$work/slurmd.log" &
daemons+=($!)
for _ in $(seq 150); do
  sinfo --noheader --states=idle --format=%n 2>/dev/null | grep -qx "$host" && break
  sleep 0.2
done
sinfo --noheader --states=idle --format=%n | grep -qx "$host" || { echo "slurm: the node did not come up" >&2; exit 1; }

# The test photos, 4 copies of 5, in poses.csv (as the tests' write_photo_sequences lays them out).
sequence=$work/photos
mkdir -p "$sequence"
echo "image,tx,ty,tz,qx,qy,qz,qw,room" >"$sequence/poses.csv"
x=0
for c in 0 1 2 3; do
  for image in pillow_flower.jpg pillow_hopper.jpg pillow_dogs_progressive.jpg vpr_q1.jpg pillow_transparent_rgba.png; do
    cp "$clip/images/$image" "$sequence/${c}_$image"
    echo "${c}_$image,$x,0,0,0,0,0,1,$([ $((x % 2)) = 1 ] && echo office || echo kitchen)" >>"$sequence/poses.csv"
    x=$((x + 1))
  done
done
model=$clip/tiny-a

"$fmloc" map build --model "$model" --sequence "$sequence" --out "$work/single.sqlite" --threads 1 2>"$work/single.log"
"$fmloc" map export "$work/single.sqlite" --out "$work/single.csv"

FMLOC=$fmloc "$repo/scripts/slurm/submit-map-build.sh" --tasks 4 --cpus 1 --wait \
  "$model" "$sequence" "$work/map.sqlite" >"$work/jobs"
"$fmloc" map export "$work/map.sqlite" --out "$work/map.csv"
parts=("$work"/map.sqlite.parts/part-*.sqlite)
[ ${#parts[@]} = 4 ] || { echo "slurm: ${#parts[@]} parts, not 4" >&2; exit 1; }
if ! cmp "$work/single.csv" "$work/map.csv"; then
  diff "$work/single.csv" "$work/map.csv" | head -n 20 >&2
  exit 1
fi
echo "slurm: 4 array tasks and the merge job give the export of one build ($(wc -l <"$work/map.csv") lines)"
ok=1
