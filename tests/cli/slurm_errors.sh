#!/usr/bin/env bash
# tests/cli/slurm_errors.sh BIN_DIR SOURCE_DIR (CTest cli.slurm_errors; needs neither Slurm nor
# root): the Slurm tools' refusals are one error line each and never hang, with Slurm absent from
# PATH, not as root, and on a bad command line; tools/batch.sbatch outside an array job refuses and,
# given an array task's variables, runs exactly its slice; tools/compare --slurm refuses a
# SLURM_CONF that is not a file before it sets up or builds anything.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
src=$(cd "$2" && pwd) || { echo "FAIL: no source folder '$2'"; exit 2; }

# expect_line STATUS PREFIX NEEDLE CMD...: CMD (at most 20 s, stdin /dev/null) exits STATUS with
# nothing on stdout and exactly one stderr line that starts "PREFIX: error: " and contains NEEDLE.
expect_line() {
  local want=$1 prefix=$2 needle=$3; shift 3
  timeout -k 2 20 "$@" >"$tmp/out" 2>"$tmp/err" </dev/null
  local rc=$? why=""
  if [[ $rc -eq 124 || $rc -eq 137 ]]; then why="hung"
  elif [[ $rc -ne $want ]]; then why="exit $rc, want $want"
  elif [[ $(wc -l <"$tmp/err") -ne 1 ]]; then why="$(wc -l <"$tmp/err") stderr lines"
  elif ! grep -q "^$prefix: error: " "$tmp/err"; then why="the line does not start '$prefix: error: '"
  elif ! grep -qF -- "$needle" "$tmp/err"; then why="no '$needle' in the line"
  elif [[ -s $tmp/out ]]; then why="output on stdout"
  fi
  if [[ -z $why ]]; then ok "$*"; return 0; fi
  fail "$*: $why"
  sed 's/^/    stderr: /' "$tmp/err" | head -n 5
  sed 's/^/    stdout: /' "$tmp/out" | head -n 5
}

local_tool="$src/tools/slurm-local"
mkdir -p "$tmp/nothing" "$tmp/t"
# No Slurm on PATH (nothing at all on it: the check comes first), nothing written to TMPDIR.
expect_line 1 tools/slurm-local "Slurm is not installed (no slurmctld slurmd" \
  env PATH="$tmp/nothing" TMPDIR="$tmp/t" /bin/bash "$local_tool" run -- true
expect_line 1 tools/slurm-local "tools/setup --slurm" env PATH="$tmp/nothing" /bin/bash "$local_tool" start "$tmp/c"
[[ -z $(ls -A "$tmp/t") && ! -e $tmp/c ]] && ok || fail "a refused start left files behind: $(ls -A "$tmp/t") $(ls -d "$tmp/c" 2>/dev/null)"

# Bad command lines: exit 2.
expect_line 2 tools/slurm-local "no command" "$local_tool"
expect_line 2 tools/slurm-local "unknown command 'begin'" "$local_tool" begin
expect_line 2 tools/slurm-local "run wants a COMMAND" "$local_tool" run
expect_line 2 tools/slurm-local "--timeout wants whole seconds" "$local_tool" run --timeout 0 -- true
expect_line 2 tools/slurm-local "unknown option '--fast'" "$local_tool" run --fast -- true
expect_line 2 tools/slurm-local "start wants one folder" "$local_tool" start
expect_line 1 tools/slurm-local "no cluster started in" "$local_tool" stop "$tmp/nothing"
"$local_tool" --help | grep -q "tools/slurm-local run \[--timeout S\] -- COMMAND" && ok || fail "slurm-local --help"

# Not root: one line, whichever check comes first here (Slurm installed or not).
if [[ $(id -u) -eq 0 ]] && command -v setpriv >/dev/null; then
  mkdir -p "$tmp/pub" && cp "$local_tool" "$tmp/pub/" && chmod 711 "$tmp" && chmod 755 "$tmp/pub"
  if command -v slurmctld >/dev/null && command -v munged >/dev/null && command -v sbatch >/dev/null; then
    needle="needs root"
  else
    needle="Slurm is not installed"
  fi
  expect_line 1 tools/slurm-local "$needle" setpriv --reuid=65534 --regid=65534 --clear-groups /bin/bash "$tmp/pub/slurm-local" run -- true
elif [[ $(id -u) -ne 0 ]]; then
  if command -v slurmctld >/dev/null && command -v munged >/dev/null && command -v sbatch >/dev/null; then
    expect_line 1 tools/slurm-local "needs root" "$local_tool" run -- true
  fi
fi

# tools/batch.sbatch: refused outside an array job, or for a task ID beyond the array.
job="$src/tools/batch.sbatch"
expect_line 2 tools/batch.sbatch "usage: sbatch --array=1-N" env -u SLURM_ARRAY_TASK_ID bash "$job"
expect_line 2 tools/batch.sbatch "not a task of a Slurm array job" \
  env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_COUNT bash "$job" "$CLI_BIN/fsmc-batch" "$tmp/parts" --seeds 2
expect_line 2 tools/batch.sbatch "submit with --array=1-3" \
  env SLURM_ARRAY_TASK_ID=4 SLURM_ARRAY_TASK_COUNT=3 bash "$job" "$CLI_BIN/fsmc-batch" "$tmp/parts" --seeds 2
[[ ! -e $tmp/parts ]] && ok || fail "a refused task wrote $tmp/parts"
# ... and as task 2 of 3 it runs slice 2/3 of the campaign with the task's CPUs as threads.
env SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_COUNT=3 SLURM_CPUS_PER_TASK=2 SLURM_ARRAY_JOB_ID=7 SLURM_JOB_ID=9 \
  SLURMD_NODENAME=n1 bash "$job" "$CLI_BIN/fsmc-batch" "$tmp/parts" --seeds 3 --mismatch 0.3 >"$tmp/task.out" 2>"$tmp/task.err" \
  || fail "batch.sbatch as task 2/3: $(cat "$tmp/task.err")"
grep -qx "tools/batch.sbatch: slice 2/3 of job 7 (task job 9) on n1" "$tmp/task.out" && ok || fail "task line: $(cat "$tmp/task.out")"
grep -q "^fsmc-batch: shard 2/3: 2 of the campaign's 6 runs -> $tmp/parts/part2 " "$tmp/task.out" && ok || fail "shard line: $(cat "$tmp/task.out")"
grep -q "^fsmc-batch: 2/2 runs, .* done in" "$tmp/task.err" && ok || fail "--progress always: $(cat "$tmp/task.err")"
"$CLI_BIN/fsmc-batch" -q --seeds 3 --mismatch 0.3 --shard 2/3 --out "$tmp/direct" || fail "fsmc-batch --shard 2/3"
cmp -s "$tmp/direct/runs.csv" "$tmp/parts/part2/runs.csv" && cmp -s "$tmp/direct/shard.json" "$tmp/parts/part2/shard.json" \
  && ok || fail "the task's slice differs from fsmc-batch --shard 2/3's"

# tools/compare --slurm with a SLURM_CONF that is no file: refused at once (no set-up, no build).
expect_line 1 tools/compare "SLURM_CONF=$tmp/none.conf is not a file" env SLURM_CONF="$tmp/none.conf" "$src/tools/compare" --slurm --out "$tmp/cmp"
expect_line 1 tools/compare "--slurm-shards, --slurm-cpus and --slurm-timeout must be at least 1" "$src/tools/compare" --slurm --slurm-shards 0 --out "$tmp/cmp"
[[ ! -e $tmp/cmp ]] && ok || fail "a refused tools/compare wrote $tmp/cmp"
cli_summary
