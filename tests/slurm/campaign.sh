#!/usr/bin/env bash
# tests/slurm/campaign.sh BIN_DIR SOURCE_DIR (CTest slurm.campaign, label slurm): the comparison's
# fsmc-batch campaign on a real, one-node Slurm cluster.
#
# tools/slurm-local run starts munged, slurmctld and slurmd on this machine (a throw-away
# configuration and state folder); the campaign (tools/compare's grid of disturbance, inertia
# mismatch and Jxz over transport can, all three controllers, 4 seeds per cell from 100001: 144
# runs) is submitted as an array job of 3 tasks, `sbatch --wait --array=1-3 tools/batch.sbatch`
# (each task: fsmc-batch --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT); the cluster is
# stopped; fsmc-batch --merge joins the slices, and runs.csv, summary.csv and summary.md must be
# byte for byte those of the same campaign run here unsharded. That the array really went through
# Slurm is checked: sbatch's job ID, each task's log (written by slurmstepd, with its task ID and
# the ID of its job), slurmctld's record of the three tasks (its job completion log: COMPLETED,
# exit 0:0, on this node), each slice's shard.json; and afterwards no daemon of the cluster is left running.
# Every step is bounded (start-up 30 s, the array 120 s; CTest TIMEOUT 300 s).
#
# Skips (exit 77) with the reason when Slurm is not installed (tools/setup --slurm installs it) or
# when not root (slurmd needs root).
set -u
. "$(dirname "${BASH_SOURCE[0]}")/../cli/lib.sh"

if [[ ${1:-} == --in-cluster ]]; then
  # campaign.sh --in-cluster BIN SRC WORK GRID...: the part that runs while the cluster is up
  # (under tools/slurm-local run, SLURM_CONF set);
  # everything it learns goes into files in WORK for the checks below.
  shift
  bin=$1 src=$2 work=$3
  shift 3
  date +%s.%N >"$work/t_up"
  cp "$(dirname "$SLURM_CONF")/daemons" "$work/daemons"
  timeout 10 sinfo -h -o '%N %t' >"$work/sinfo.txt" 2>&1
  timeout -k 5 120 sbatch --parsable --wait --array=1-3 --cpus-per-task=1 --job-name=fsmc-campaign \
    --output="$work/logs/%A_%a.log" "$src/tools/batch.sbatch" "$bin/fsmc-batch" "$work/parts" "$@" \
    >"$work/sbatch.out" 2>"$work/sbatch.err"
  echo $? >"$work/sbatch.rc"
  date +%s.%N >"$work/t_array"
  # slurmctld's record of every finished job (jobcomp/filetxt), wherever the cluster keeps it.
  comp=$(timeout 10 scontrol show config | sed -n 's/^JobCompLoc *= *//p')
  cp "$comp" "$work/jobcomp.txt" 2>"$work/jobcomp.err"
  exit 0
fi

cli_setup "$1"
src=$(cd "$2" && pwd) || { echo "FAIL: no source folder '$2'"; exit 2; }

missing=()
for c in slurmctld slurmd sbatch sinfo scontrol munged; do command -v "$c" >/dev/null 2>&1 || missing+=("$c"); done
if ((${#missing[@]})); then
  echo "SKIP: Slurm is not installed (no ${missing[*]}); as root: tools/setup --slurm"
  exit 77
fi
if [[ $(id -u) -ne 0 ]]; then
  echo "SKIP: a local Slurm cluster needs root (slurmd); run the slurm label as root"
  exit 77
fi

echo '{"transport": "can"}' >"$tmp/base.json"
grid=(--config "$tmp/base.json" --controller fsmc --controller smc --controller pid --seeds 4 --first-seed 100001
      --noise-dbw 1 --noise-dbw 6 --no-noise --mismatch 0 --mismatch 0.3 --jxz 0 --jxz 0.002)
"$CLI_BIN/fsmc-batch" -q "${grid[@]}" --threads 2 --out "$tmp/all" || fail "the unsharded run"

mkdir -p "$tmp/logs"
t0=$(date +%s.%N)
timeout -k 10 200 "$src/tools/slurm-local" run --timeout 30 -- \
  bash "${BASH_SOURCE[0]}" --in-cluster "$CLI_BIN" "$src" "$tmp" "${grid[@]}" 2>"$tmp/cluster.err"
rc=$?
t_stopped=$(date +%s.%N)
[[ $rc -eq 0 ]] && ok || { fail "tools/slurm-local run: exit $rc: $(tail -n 3 "$tmp/cluster.err")"; cli_summary; exit 1; }
grep -q "^tools/slurm-local: node .* idle after" "$tmp/cluster.err" && ok || fail "no start-up line: $(cat "$tmp/cluster.err")"
host=$(hostname -s)
[[ $(cat "$tmp/sinfo.txt") == "$host idle" ]] && ok || fail "sinfo before the array: $(cat "$tmp/sinfo.txt")"

# The daemons are gone: munged, slurmctld and slurmd, by the process IDs the cluster recorded.
[[ $(cut -d' ' -f1 "$tmp/daemons" | tr '\n' ' ') == "munged slurmctld slurmd " ]] && ok \
  || fail "the cluster's daemons: $(cat "$tmp/daemons")"
while read -r name pid; do
  kill -0 "$pid" 2>/dev/null && fail "$name (pid $pid) still runs after the cluster stopped" || ok
done <"$tmp/daemons"

# The array went through Slurm: a job ID, three task logs naming it, slurmctld's record of the tasks.
[[ $(cat "$tmp/sbatch.rc") == 0 ]] && ok || fail "sbatch --wait: exit $(cat "$tmp/sbatch.rc"): $(cat "$tmp/sbatch.err")"
jobid=$(cut -d';' -f1 "$tmp/sbatch.out" | head -n 1)
[[ $jobid =~ ^[0-9]+$ ]] && ok || fail "sbatch --parsable printed no job ID: '$(cat "$tmp/sbatch.out")'"
for k in 1 2 3; do
  log="$tmp/logs/${jobid}_$k.log"
  if [[ ! -f $log ]]; then fail "no log of array task $k ($log)"; continue; fi
  grep -q "^tools/batch.sbatch: slice $k/3 of job $jobid (task job [0-9]*) on $host$" "$log" && ok \
    || fail "task $k's log does not name its slice, job and node: $(head -c 300 "$log")"
  grep -q "^fsmc-batch: shard $k/3: 48 of the campaign's 144 runs -> $tmp/parts/part$k " "$log" && ok \
    || fail "task $k's log has no shard line: $(head -c 300 "$log")"
  /usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); sys.exit(0 if (d["shard"], d["of"], d["cases"]) == (int(sys.argv[2]), 3, 144) else 1)' \
    "$tmp/parts/part$k/shard.json" "$k" 2>/dev/null && ok || fail "part$k/shard.json is not slice $k of 3 of 144 runs"
  record=$(grep " ArrayJobId=$jobid ArrayTaskId=$k " "$tmp/jobcomp.txt" 2>/dev/null)
  [[ $record == *" JobState=COMPLETED "* && $record == *" ExitCode=0:0 "* && $record == *" NodeList=$host "* ]] && ok \
    || fail "slurmctld's record of task $k: ${record:-none in: $(head -c 300 "$tmp/jobcomp.txt" "$tmp/jobcomp.err")}"
done
n=$(grep -c " ArrayJobId=$jobid " "$tmp/jobcomp.txt" 2>/dev/null)
[[ $n == 3 ]] && ok || fail "slurmctld recorded ${n:-no} tasks of job $jobid, not 3"

# The merge is the unsharded run, byte for byte.
t_merge=$(date +%s.%N)
"$CLI_BIN/fsmc-batch" -q --merge "$tmp/parts/part1" "$tmp/parts/part2" "$tmp/parts/part3" --out "$tmp/merged" \
  || fail "fsmc-batch --merge"
t_end=$(date +%s.%N)
for f in runs.csv summary.csv summary.md; do
  cmp -s "$tmp/all/$f" "$tmp/merged/$f" && ok || fail "merged $f differs from the unsharded run's"
done
[[ $(wc -l <"$tmp/merged/runs.csv") == 145 ]] && ok || fail "merged runs.csv: $(wc -l <"$tmp/merged/runs.csv") lines, not 145"

awk -v j="$jobid" -v t0="$t0" -v up="$(cat "$tmp/t_up")" -v ar="$(cat "$tmp/t_array")" -v st="$t_stopped" \
    -v m0="$t_merge" -v m1="$t_end" 'BEGIN { printf "slurm.campaign: job %s; cluster up %.1f s, array of 3 tasks %.1f s, " \
    "stopped %.1f s, merge %.2f s\n", j, up - t0, ar - up, st - ar, m1 - m0 }'
cli_summary
