#!/usr/bin/env bash
# Bad input to every program (fsmc-sil, fsmc-fc, fsmc-plant, fsmc-send, fsmc-log, fsmc-pil,
# fsmc-batch): exactly one clear line on stderr starting "PROG: error:", a non-zero exit that is not
# a signal or a timeout (no "terminate called", no stack trace, no core, no hang), nothing on
# stdout, no output folder left half-written; --help exits 0; and good input to fsmc-sil works.
#
#   tests/cli/cli_errors.sh path/to/fsmc-sil        (the other programs are found beside it)
#
# The cases are a table, one line per case: `bad TOOL "CASE" NEEDLE ARGS...` (NEEDLE must appear
# in the error line), `help TOOL`. A failing case prints "FAIL: TOOL / CASE" and the output.
set -u
sil="$1"
bin=$(cd "$(dirname "$sil")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 2  # a core file would land here
fails=0; passes=0; xfails=0
# Known failures in files this test's owner may not change: "TOOL/CASE" -> why. Reported as XFAIL,
# not counted as failures; a case that starts passing is reported as XPASS.
declare -A known=(
)

run() {  # run TOOL ARGS...: into $tmp/out, $tmp/err, $rc; never longer than 10 s
  local tool="$1"; shift
  timeout -k 2 10 "$bin/$tool" "$@" >"$tmp/out" 2>"$tmp/err" </dev/null
  rc=$?
}

bad() {  # bad TOOL CASE NEEDLE ARGS...
  local tool="$1" what="$2" needle="$3"; shift 3
  rm -f "$tmp"/core*
  run "$tool" "$@"
  local lines; lines=$(wc -l <"$tmp/err")
  local why=""
  if [ "$rc" -eq 0 ]; then why="exit 0"
  elif [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then why="hung (killed after 10 s)"
  elif [ "$rc" -ge 128 ]; then why="killed by signal $((rc - 128))"
  elif [ "$lines" -ne 1 ]; then why="$lines stderr lines"
  elif ! grep -q "^$tool: error: " "$tmp/err"; then why="line does not start '$tool: error: '"
  elif ! grep -qF -- "$needle" "$tmp/err"; then why="no '$needle' in the line"
  elif grep -qE "terminate called|what\(\)|Aborted|AddressSanitizer" "$tmp/err"; then why="crash text"
  elif [ -s "$tmp/out" ]; then why="output on stdout"
  elif ls "$tmp"/core* >/dev/null 2>&1; then why="core dumped"
  fi
  if [ -n "$why" ] && [ -n "${known[$tool/$what]:-}" ]; then
    xfails=$((xfails + 1))
    echo "XFAIL: $tool / $what: $why (known: ${known[$tool/$what]})"
  elif [ -z "$why" ]; then
    passes=$((passes + 1))
    [ -n "${known[$tool/$what]:-}" ] && echo "XPASS: $tool / $what now passes: remove it from the known failures"
    [ -n "${CLI_ERRORS_VERBOSE:-}" ] && echo "ok: $tool / $what: rc=$rc: $(cat "$tmp/err")"
  else
    fails=$((fails + 1))
    echo "FAIL: $tool / $what: $why (rc=$rc):"; head -c 2000 "$tmp/err" | sed 's/^/    stderr: /'
    head -c 500 "$tmp/out" | sed 's/^/    stdout: /'
  fi
}

help() {  # help TOOL: --help prints usage on stdout, nothing on stderr, exit 0
  local tool="$1"
  run "$tool" --help
  if [ "$rc" -eq 0 ] && grep -q -i "usage" "$tmp/out" && [ ! -s "$tmp/err" ]; then passes=$((passes + 1)); else
    fails=$((fails + 1)); echo "FAIL: $tool / --help (rc=$rc)"; head -5 "$tmp/err"; fi
}

# Inputs.
printf '{"dt": 0.001,' >"$tmp/broken.json"
printf '{"lambda": [5, 5]}' >"$tmp/short.json"
printf '{"colour": "red"}' >"$tmp/unknown.json"
printf '{"target": [0, 1.6, 0]}' >"$tmp/pitch.json"
printf '0 0 0 0\n1 0 0\n' >"$tmp/short_line.sched"
printf '0 0 0 0\n1 0 nan 0\n' >"$tmp/nan.sched"
printf '2 0 0 0\n1 0 0 0\n' >"$tmp/decreasing.sched"
printf '# nothing\n' >"$tmp/empty.sched"
printf '0 0 0.1.2 0\n' >"$tmp/bad_num.sched"
printf '(0000000000.001000) vcan0 100#F80177047C0500B4\n' >"$tmp/good.log"
printf '(0000000000.001000) vcan0 100#F80177047C0500B4\nnot a candump line\n' >"$tmp/bad.log"
printf 'not an ELF\n' >"$tmp/fake.elf"
mkdir -p "$tmp/adir"
nope="$tmp/nope"          # does not exist
dir="$tmp/adir"           # a directory where a file is expected
ro=/proc/fsmc-cannot-write  # an output folder that cannot be created
nocan=nosuch0             # no such CAN interface

# ---- fsmc-sil ---------------------------------------------------------------------------------
bad  fsmc-sil "unknown option"        "--bogus"          --bogus --out "$tmp/x"
bad  fsmc-sil "missing value"         "--duration"       --out "$tmp/x" --duration
bad  fsmc-sil "bad controller"        "controller"       --controller pid --out "$tmp/x"
bad  fsmc-sil "non-numeric duration"  "duration"         --duration fast --out "$tmp/x"
bad  fsmc-sil "negative duration"     "duration"         --duration -1 --out "$tmp/x"
bad  fsmc-sil "missing config file"   "nope"             --config "$nope.json" --out "$tmp/x"
bad  fsmc-sil "config is a directory" "adir"             --config "$dir" --out "$tmp/x"
bad  fsmc-sil "malformed JSON"        "not valid JSON"   --config "$tmp/broken.json" --out "$tmp/x"
bad  fsmc-sil "short array"           "'lambda'"         --config "$tmp/short.json" --out "$tmp/x"
bad  fsmc-sil "unknown key"           "'colour'"         --config "$tmp/unknown.json" --out "$tmp/x"
bad  fsmc-sil "pitch beyond limit"    "pitch target"     --config "$tmp/pitch.json" --out "$tmp/x"
bad  fsmc-sil "target needs three"    "target"           --target 0.1 0.2 --out "$tmp/x"
bad  fsmc-sil "noise and no noise"    "excludes"         --no-noise --noise-dbw 1 --out "$tmp/x"
bad  fsmc-sil "no output folder"      "--out"
bad  fsmc-sil "no CAN interface"      "CAN"              --bus "$nocan" --duration 0.01 --out "$tmp/xbus"
bad  fsmc-sil "unwritable output"     "cannot"           --duration 0.01 --out "$ro"
help fsmc-sil
[ ! -e "$tmp/x" ] || { echo "FAIL: fsmc-sil / a rejected run left $tmp/x"; fails=$((fails + 1)); rm -rf "$tmp/x"; }
what="no CAN interface leaves no folder"
if [ ! -e "$tmp/xbus" ]; then passes=$((passes + 1)); [ -n "${known[fsmc-sil/$what]:-}" ] && echo "XPASS: fsmc-sil / $what"
elif [ -n "${known[fsmc-sil/$what]:-}" ]; then xfails=$((xfails + 1)); echo "XFAIL: fsmc-sil / $what (known: ${known[fsmc-sil/$what]})"
else fails=$((fails + 1)); echo "FAIL: fsmc-sil / $what"; fi

# ---- fsmc-fc ----------------------------------------------------------------------------------
bad  fsmc-fc "unknown option"         "--bogus"          --can "$nocan" --bogus
bad  fsmc-fc "missing value"          "--can"            --can
bad  fsmc-fc "no interface given"     "--can"
bad  fsmc-fc "non-numeric duration"   "'fast' is not a number" --can "$nocan" --duration fast
bad  fsmc-fc "NaN duration"           "nan is outside"   --can "$nocan" --duration nan
bad  fsmc-fc "non-integer idle time"  "not a whole number" --can "$nocan" --idle-exit-ms 1.5
bad  fsmc-fc "bad mode"               "--mode"           --can "$nocan" --mode fast
bad  fsmc-fc "missing config file"    "nope"             --can "$nocan" --config "$nope.json"
bad  fsmc-fc "config is a directory"  "adir"             --can "$nocan" --config "$dir"
bad  fsmc-fc "malformed JSON"         "not valid JSON"   --can "$nocan" --config "$tmp/broken.json"
bad  fsmc-fc "no CAN interface"       "CAN"              --can "$nocan"
bad  fsmc-fc "unwritable stats"       "$ro"              --can "$nocan" --stats "$ro/stats.json"
help fsmc-fc

# ---- fsmc-plant -------------------------------------------------------------------------------
bad  fsmc-plant "unknown option"        "--bogus"        --can "$nocan" --out "$tmp/p" --bogus
bad  fsmc-plant "missing value"         "--out"          --can "$nocan" --out
bad  fsmc-plant "no interface given"    "--can"          --out "$tmp/p"
bad  fsmc-plant "non-numeric duration"  "'fast' is not a valid number" --can "$nocan" --out "$tmp/p" --duration fast
bad  fsmc-plant "reply timeout range"   "0 is outside"   --can "$nocan" --out "$tmp/p" --reply-timeout-ms 0
bad  fsmc-plant "missing config file"   "nope"           --can "$nocan" --out "$tmp/p" --config "$nope.json"
bad  fsmc-plant "config is a directory" "adir"           --can "$nocan" --out "$tmp/p" --config "$dir"
bad  fsmc-plant "malformed JSON"        "not valid JSON" --can "$nocan" --out "$tmp/p" --config "$tmp/broken.json"
bad  fsmc-plant "no CAN interface"      "CAN"            --can "$nocan" --out "$tmp/p"
bad  fsmc-plant "unwritable output"     "$ro"            --can "$nocan" --out "$ro"
help fsmc-plant

# ---- fsmc-send --------------------------------------------------------------------------------
bad  fsmc-send "unknown option"         "--bogus"        --print --bogus
bad  fsmc-send "missing values"         "--target"       --print --target 0.1
bad  fsmc-send "non-numeric target"     "--target: 'a,b,c' is not a valid number" --print --target a b c
bad  fsmc-send "NaN target"             "finite"         --print --target nan 0 0
bad  fsmc-send "non-numeric counter"    "--counter: 'x' is not a whole number" --print --target 0 0 0 --counter x
bad  fsmc-send "counter out of range"   "--counter: 16 is outside [0, 15]" --print --target 0 0 0 --counter 16
bad  fsmc-send "pitch beyond limit"     "pitch target"   --print --target 0 1.6 0
bad  fsmc-send "nothing to send"        "nothing to send" --print
bad  fsmc-send "no interface given"     "--can"          --target 0 0 0
bad  fsmc-send "missing schedule"       "nope"           --can "$nocan" --schedule "$nope.sched"
bad  fsmc-send "schedule is a directory" "adir"          --can "$nocan" --schedule "$dir"
bad  fsmc-send "schedule short line"    "short_line.sched:2: expected" --can "$nocan" --schedule "$tmp/short_line.sched"
bad  fsmc-send "schedule NaN"           "nan.sched:2: target angles must be finite" --can "$nocan" --schedule "$tmp/nan.sched"
bad  fsmc-send "schedule decreasing"    "decreasing.sched:2: times must not decrease" --can "$nocan" --schedule "$tmp/decreasing.sched"
bad  fsmc-send "schedule empty"         "has no setpoints" --can "$nocan" --schedule "$tmp/empty.sched"
bad  fsmc-send "schedule not a number"  "bad_num.sched:1: theta '0.1.2' is not a number" --can "$nocan" --schedule "$tmp/bad_num.sched"
bad  fsmc-send "no CAN interface"       "CAN"            --can "$nocan" --target 0 0 0
help fsmc-send

# ---- fsmc-log ---------------------------------------------------------------------------------
bad  fsmc-log "unknown option"          "--bogus"        --decode "$tmp/good.log" --bogus
bad  fsmc-log "missing value"           "--decode"       --decode
bad  fsmc-log "nothing to do"           "--decode"
bad  fsmc-log "non-numeric duration"    "'fast' is not a number" --can "$nocan" --out "$tmp/l.log" --duration fast
bad  fsmc-log "negative duration"       "-1 is outside"  --can "$nocan" --out "$tmp/l.log" --duration -1
bad  fsmc-log "missing log"             "nope"           --decode "$nope.log"
bad  fsmc-log "log is a directory"      "adir"           --decode "$dir"
bad  fsmc-log "bad log line"            "bad.log:2"      --decode "$tmp/bad.log"
bad  fsmc-log "no CAN interface"        "CAN"            --can "$nocan" --out "$tmp/l.log"
bad  fsmc-log "unwritable CSV"          "$ro"            --decode "$tmp/good.log" --csv "$ro/a.csv"
help fsmc-log

# ---- fsmc-pil (no CAN interface: its link is QEMU's serial line; a missing QEMU instead) -------
bad  fsmc-pil "unknown option"          "--bogus"        --image "$tmp/fake.elf" --bogus
bad  fsmc-pil "missing value"           "--image"        --image
bad  fsmc-pil "no image given"          "--image"
bad  fsmc-pil "non-numeric duration"    "'fast' is not a valid number" --image "$tmp/fake.elf" --duration fast
bad  fsmc-pil "icount out of range"     "11 is outside"  --image "$tmp/fake.elf" --icount 11
bad  fsmc-pil "missing ELF"             "nope"           --image "$nope.elf" --out "$tmp/pil"
bad  fsmc-pil "ELF is a directory"      "adir' is a directory" --image "$dir" --out "$tmp/pil"
bad  fsmc-pil "missing config file"     "nope"           --image "$tmp/fake.elf" --config "$nope.json"
bad  fsmc-pil "config is a directory"   "adir"           --image "$tmp/fake.elf" --config "$dir"
bad  fsmc-pil "no QEMU"                 "qemu"           --image "$tmp/fake.elf" --qemu "$nope-qemu" --out "$tmp/pil"
bad  fsmc-pil "not an ELF"              "QEMU"           --image "$tmp/fake.elf" --out "$tmp/pil" --ready-timeout 5
bad  fsmc-pil "unwritable output"       "$ro"            --image "$tmp/fake.elf" --out "$ro"
help fsmc-pil

# ---- fsmc-batch (no CAN interface) ------------------------------------------------------------
bad  fsmc-batch "unknown option"        "--bogus"        --out "$tmp/b" --bogus
bad  fsmc-batch "missing value"         "--out"          --out
bad  fsmc-batch "no output folder"      "--out"
bad  fsmc-batch "non-numeric seeds"     "'many' is not a whole number" --out "$tmp/b" --seeds many
bad  fsmc-batch "seeds out of range"    "0 is outside"   --out "$tmp/b" --seeds 0
bad  fsmc-batch "non-numeric threads"   "'-1' is not a valid number" --out "$tmp/b" --threads -1
bad  fsmc-batch "bad controller"        "--controller"   --out "$tmp/b" --controller pid
bad  fsmc-batch "missing config file"   "nope"           --out "$tmp/b" --config "$nope.json"
bad  fsmc-batch "config is a directory" "adir"           --out "$tmp/b" --config "$dir"
bad  fsmc-batch "malformed JSON"        "not valid JSON" --out "$tmp/b" --config "$tmp/broken.json"
bad  fsmc-batch "unwritable output"     "cannot create $ro" --out "$ro" --seeds 1 --controller fsmc --mismatch 0 --threads 1
help fsmc-batch
[ ! -e "$tmp/b" ] || { echo "FAIL: fsmc-batch / a rejected run left $tmp/b"; fails=$((fails + 1)); }

# ---- good input: a short run writes its three files; --print-config prints JSON that feeds back.
if "$sil" -q --duration 0.05 --out "$tmp/ok" && [ -s "$tmp/ok/config.json" ] \
   && [ -s "$tmp/ok/trajectory.csv" ] && [ -s "$tmp/ok/summary.json" ] \
   && [ "$(wc -l <"$tmp/ok/trajectory.csv")" -eq 51 ]; then passes=$((passes + 1)); else
  fails=$((fails + 1)); echo "FAIL: fsmc-sil / a good short run"; fi
if "$sil" --print-config --seed 5 >"$tmp/printed.json" && "$sil" -q --config "$tmp/printed.json" \
   --duration 0.01 --out "$tmp/ok2" && grep -q '"seed": 5' "$tmp/ok2/config.json"; then
  passes=$((passes + 1)); else fails=$((fails + 1)); echo "FAIL: fsmc-sil / --print-config round trip"; fi
# fsmc-send --print with a good target prints one cansend frame.
if "$bin/fsmc-send" --print --counter 1 --target 0.3 0.7 1.2 2>/dev/null | grep -qE '^120#[0-9A-F]{16}$'; then
  passes=$((passes + 1)); else fails=$((fails + 1)); echo "FAIL: fsmc-send / --print a good target"; fi
# fsmc-log --decode of a good log.
if "$bin/fsmc-log" --decode "$tmp/good.log" --csv "$tmp/good.csv" -q && [ -s "$tmp/good.csv" ]; then
  passes=$((passes + 1)); else fails=$((fails + 1)); echo "FAIL: fsmc-log / --decode a good log"; fi

echo "$passes passed, $fails failed, $xfails known failures"
[ "$fails" -eq 0 ]
