#!/usr/bin/env bash
# Bad input to every program (fsmc-sil, fsmc-fc, fsmc-plant, fsmc-send, fsmc-log, fsmc-pil,
# fsmc-batch): exactly one clear line on stderr starting "PROG: error:", a non-zero exit that is not
# a signal or a timeout (no "terminate called", no stack trace, no core, no hang), nothing on
# stdout, no output folder left half-written; --help exits 0; and good input to fsmc-sil works.
#
#   tests/cli/cli_errors.sh path/to/fsmc-sil        (the other programs are found beside it)
#
# The cases are a table, one line per case: `expect_error TOOL "CASE" NEEDLE ARGS...` (the checker
# in lib.sh; NEEDLE must appear in the error line), `help TOOL`. A failing case prints
# "FAIL: TOOL / CASE" and the output. CLI_VERBOSE=1 (or CLI_ERRORS_VERBOSE=1) prints passes too.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$(dirname "$1")"
bin=$CLI_BIN; sil="$bin/fsmc-sil"
CLI_VERBOSE=${CLI_VERBOSE:-${CLI_ERRORS_VERBOSE:-}}
# Known failures in files this test's owner may not change: "TOOL/CASE" -> why. Reported as XFAIL,
# not counted as failures; a case that starts passing is reported as XPASS.
CLI_KNOWN=(
)

help() {  # help TOOL: --help prints usage on stdout, nothing on stderr, exit 0
  local tool="$1"
  cli_run "$tool" --help
  if [ "$rc" -eq 0 ] && grep -q -i "usage" "$tmp/out" && [ ! -s "$tmp/err" ]; then ok "$tool / --help"; else
    fail "$tool / --help (rc=$rc)"; head -5 "$tmp/err"; fi
}

# Inputs.
printf '{"dt": 0.001,' >"$tmp/broken.json"
printf '{"lambda": [5, 5]}' >"$tmp/short.json"
printf '{"colour": "red"}' >"$tmp/unknown.json"
printf '{"target": [0, 1.6, 0]}' >"$tmp/pitch.json"
printf '{"pid": {"yaw_weight": 1.5}}' >"$tmp/yaw_weight.json"
printf '0 0 0 0\n1 0 0\n' >"$tmp/short_line.sched"
printf '0 0 0 0\n1 0 nan 0\n' >"$tmp/nan.sched"
printf '2 0 0 0\n1 0 0 0\n' >"$tmp/decreasing.sched"
printf '# nothing\n' >"$tmp/empty.sched"
printf '3 0 0 0\n3 0 0 1\n' >"$tmp/same_time.sched"
printf '{"setpoints": [[1, 0, 0, 0]]}' >"$tmp/setpoints.json"
printf '0 0.3 0.7 1.2\n0.02 -0.2, 0.1, 0.5\n' >"$tmp/good.sched"
printf '0 0 0.1.2 0\n' >"$tmp/bad_num.sched"
printf '(0000000000.001000) vcan0 100#F80177047C0500B4\n' >"$tmp/good.log"
printf '(0000000000.001000) vcan0 100#F80177047C0500B4\nnot a candump line\n' >"$tmp/bad.log"
printf 'not an ELF\n' >"$tmp/fake.elf"
# An image's tags as the firmware keeps them (firmware/board/main.cpp): an -imu image.
printf 'ELF FSMC-QEMU-MACHINE=netduinoplus2\0 FSMC-SENSORS=imu\0' >"$tmp/imu.elf"
mkdir -p "$tmp/adir"
nope="$tmp/nope"          # does not exist
dir="$tmp/adir"           # a directory where a file is expected
ro=/proc/fsmc-cannot-write  # an output folder that cannot be created
nocan=nosuch0             # no such CAN interface

# ---- fsmc-sil ---------------------------------------------------------------------------------
expect_error fsmc-sil "unknown option"        "--bogus"          --bogus --out "$tmp/x"
expect_error fsmc-sil "missing value"         "--duration"       --out "$tmp/x" --duration
expect_error fsmc-sil "bad controller"        "controller"       --controller lqr --out "$tmp/x"
expect_error fsmc-sil "bad sensors"           "sensors"          --sensors gps --out "$tmp/x"
expect_error fsmc-sil "non-numeric duration"  "duration"         --duration fast --out "$tmp/x"
expect_error fsmc-sil "negative duration"     "duration"         --duration -1 --out "$tmp/x"
expect_error fsmc-sil "missing config file"   "nope"             --config "$nope.json" --out "$tmp/x"
expect_error fsmc-sil "config is a directory" "adir"             --config "$dir" --out "$tmp/x"
expect_error fsmc-sil "malformed JSON"        "not valid JSON"   --config "$tmp/broken.json" --out "$tmp/x"
expect_error fsmc-sil "short array"           "'lambda'"         --config "$tmp/short.json" --out "$tmp/x"
expect_error fsmc-sil "unknown key"           "'colour'"         --config "$tmp/unknown.json" --out "$tmp/x"
expect_error fsmc-sil "pitch beyond limit"    "pitch target"     --config "$tmp/pitch.json" --out "$tmp/x"
expect_error fsmc-sil "target needs three"    "target"           --target 0.1 0.2 --out "$tmp/x"
expect_error fsmc-sil "noise and no noise"    "excludes"         --no-noise --noise-dbw 1 --out "$tmp/x"
expect_error fsmc-sil "no output folder"      "--out"
expect_error fsmc-sil "no CAN interface"      "CAN"              --bus "$nocan" --duration 0.01 --out "$tmp/xbus"
expect_error fsmc-sil "unwritable output"     "cannot"           --duration 0.01 --out "$ro"
expect_error fsmc-sil "schedule missing"      "cannot open schedule" --schedule "$nope" --out "$tmp/x"
expect_error fsmc-sil "schedule times equal"  "'setpoints[1]' must come after" --schedule "$tmp/same_time.sched" --out "$tmp/x"
expect_error fsmc-sil "schedule past the end" "0 < t < duration" --schedule "$tmp/same_time.sched" --duration 2 --out "$tmp/x"
expect_error fsmc-sil "schedule over a real bus" "not over a real interface" --bus "$nocan" --config "$tmp/setpoints.json" --out "$tmp/x"
expect_error fsmc-sil "schedule and target"   "excludes"         --schedule "$tmp/good.sched" --target 0 0 0 --out "$tmp/x"
help         fsmc-sil
[ ! -e "$tmp/x" ] || { fail "fsmc-sil / a rejected run left $tmp/x"; rm -rf "$tmp/x"; }
cli_result fsmc-sil "no CAN interface leaves no folder" "$([ -e "$tmp/xbus" ] && echo "$tmp/xbus exists")"

# ---- fsmc-fc ----------------------------------------------------------------------------------
expect_error fsmc-fc "unknown option"         "--bogus"          --can "$nocan" --bogus
expect_error fsmc-fc "missing value"          "--can"            --can
expect_error fsmc-fc "no interface given"     "--can"
expect_error fsmc-fc "non-numeric duration"   "'fast' is not a number" --can "$nocan" --duration fast
expect_error fsmc-fc "NaN duration"           "nan is outside"   --can "$nocan" --duration nan
expect_error fsmc-fc "spin beyond a second"   "--spin-us"        --can "$nocan" --mode realtime --spin-us 2000000
expect_error fsmc-plant "negative spin"        "--spin-us"        --can "$nocan" --out "$tmp/x" --mode realtime --spin-us -5
expect_error fsmc-fc "non-integer idle time"  "not a whole number" --can "$nocan" --idle-exit-ms 1.5
expect_error fsmc-fc "bad mode"               "--mode"           --can "$nocan" --mode fast
expect_error fsmc-fc "missing config file"    "nope"             --can "$nocan" --config "$nope.json"
expect_error fsmc-fc "config is a directory"  "adir"             --can "$nocan" --config "$dir"
expect_error fsmc-fc "malformed JSON"         "not valid JSON"   --can "$nocan" --config "$tmp/broken.json"
expect_error fsmc-fc "no CAN interface"       "CAN"              --can "$nocan"
expect_error fsmc-fc "unwritable stats"       "$ro"              --can "$nocan" --stats "$ro/stats.json"
help         fsmc-fc

# ---- fsmc-plant -------------------------------------------------------------------------------
expect_error fsmc-plant "unknown option"        "--bogus"        --can "$nocan" --out "$tmp/p" --bogus
expect_error fsmc-plant "missing value"         "--out"          --can "$nocan" --out
expect_error fsmc-plant "setpoints in the config" "not by fsmc-plant" --can "$nocan" --out "$tmp/p" --config "$tmp/setpoints.json"
expect_error fsmc-plant "no interface given"    "--can"          --out "$tmp/p"
expect_error fsmc-plant "non-numeric duration"  "'fast' is not a valid number" --can "$nocan" --out "$tmp/p" --duration fast
expect_error fsmc-plant "reply timeout range"   "0 is outside"   --can "$nocan" --out "$tmp/p" --reply-timeout-ms 0
expect_error fsmc-plant "missing config file"   "nope"           --can "$nocan" --out "$tmp/p" --config "$nope.json"
expect_error fsmc-plant "config is a directory" "adir"           --can "$nocan" --out "$tmp/p" --config "$dir"
expect_error fsmc-plant "malformed JSON"        "not valid JSON" --can "$nocan" --out "$tmp/p" --config "$tmp/broken.json"
expect_error fsmc-plant "no CAN interface"      "CAN"            --can "$nocan" --out "$tmp/p"
expect_error fsmc-plant "unwritable output"     "$ro"            --can "$nocan" --out "$ro"
help         fsmc-plant

# ---- fsmc-send --------------------------------------------------------------------------------
expect_error fsmc-send "unknown option"         "--bogus"        --print --bogus
expect_error fsmc-send "missing values"         "--target"       --print --target 0.1
expect_error fsmc-send "non-numeric target"     "--target: 'a,b,c' is not a valid number" --print --target a b c
expect_error fsmc-send "NaN target"             "finite"         --print --target nan 0 0
expect_error fsmc-send "non-numeric counter"    "--counter: 'x' is not a whole number" --print --target 0 0 0 --counter x
expect_error fsmc-send "counter out of range"   "--counter: 16 is outside [0, 15]" --print --target 0 0 0 --counter 16
expect_error fsmc-send "pitch beyond limit"     "pitch target"   --print --target 0 1.6 0
expect_error fsmc-send "nothing to send"        "nothing to send" --print
expect_error fsmc-send "no interface given"     "--can"          --target 0 0 0
expect_error fsmc-send "missing schedule"       "nope"           --can "$nocan" --schedule "$nope.sched"
expect_error fsmc-send "schedule is a directory" "adir"          --can "$nocan" --schedule "$dir"
expect_error fsmc-send "schedule short line"    "short_line.sched:2: expected" --can "$nocan" --schedule "$tmp/short_line.sched"
expect_error fsmc-send "schedule NaN"           "nan.sched:2: target angles must be finite" --can "$nocan" --schedule "$tmp/nan.sched"
expect_error fsmc-send "schedule decreasing"    "decreasing.sched:2: times must not decrease" --can "$nocan" --schedule "$tmp/decreasing.sched"
expect_error fsmc-send "schedule empty"         "has no setpoints" --can "$nocan" --schedule "$tmp/empty.sched"
expect_error fsmc-send "schedule not a number"  "bad_num.sched:1: theta '0.1.2' is not a number" --can "$nocan" --schedule "$tmp/bad_num.sched"
expect_error fsmc-send "no CAN interface"       "CAN"            --can "$nocan" --target 0 0 0
help         fsmc-send

# ---- fsmc-log ---------------------------------------------------------------------------------
expect_error fsmc-log "unknown option"          "--bogus"        --decode "$tmp/good.log" --bogus
expect_error fsmc-log "missing value"           "--decode"       --decode
expect_error fsmc-log "nothing to do"           "--decode"
expect_error fsmc-log "non-numeric duration"    "'fast' is not a number" --can "$nocan" --out "$tmp/l.log" --duration fast
expect_error fsmc-log "negative duration"       "-1 is outside"  --can "$nocan" --out "$tmp/l.log" --duration -1
expect_error fsmc-log "missing log"             "nope"           --decode "$nope.log"
expect_error fsmc-log "log is a directory"      "adir"           --decode "$dir"
expect_error fsmc-log "bad log line"            "bad.log:2"      --decode "$tmp/bad.log"
expect_error fsmc-log "no CAN interface"        "CAN"            --can "$nocan" --out "$tmp/l.log"
expect_error fsmc-log "unwritable CSV"          "$ro"            --decode "$tmp/good.log" --csv "$ro/a.csv"
help         fsmc-log

# ---- fsmc-pil (no CAN interface: its link is QEMU's serial line; a missing QEMU instead) -------
expect_error fsmc-pil "unknown option"          "--bogus"        --image "$tmp/fake.elf" --bogus
expect_error fsmc-pil "missing value"           "--image"        --image
expect_error fsmc-pil "no image given"          "--image"
expect_error fsmc-pil "non-numeric duration"    "'fast' is not a valid number" --image "$tmp/fake.elf" --duration fast
expect_error fsmc-pil "icount out of range"     "11 is outside"  --image "$tmp/fake.elf" --icount 11
expect_error fsmc-pil "missing ELF"             "nope"           --image "$nope.elf" --out "$tmp/pil"
expect_error fsmc-pil "ELF is a directory"      "adir' is a directory" --image "$dir" --out "$tmp/pil"
expect_error fsmc-pil "missing config file"     "nope"           --image "$tmp/fake.elf" --config "$nope.json"
expect_error fsmc-pil "config is a directory"   "adir"           --image "$tmp/fake.elf" --config "$dir"
expect_error fsmc-pil "setpoints in the config" "not by fsmc-pil" --image "$tmp/fake.elf" --config "$tmp/setpoints.json"
expect_error fsmc-pil "image names no machine"  "names no QEMU machine" --image "$tmp/fake.elf" --out "$tmp/pil"
expect_error fsmc-pil "unknown machine"         "--machine"      --image "$tmp/fake.elf" --machine lm3s6965evb
expect_error fsmc-pil "unknown serial link"     "--serial-link"  --image "$tmp/fake.elf" --serial-link tcp
expect_error fsmc-pil "no QEMU"                 "qemu"           --image "$tmp/fake.elf" --machine netduinoplus2 --qemu "$nope-qemu" --out "$tmp/pil"
expect_error fsmc-pil "not an ELF"              "QEMU"           --image "$tmp/fake.elf" --machine netduino2 --out "$tmp/pil" --ready-timeout 5
expect_error fsmc-pil "unwritable output"       "$ro"            --image "$tmp/fake.elf" --out "$ro"
expect_error fsmc-pil "unknown sensors"         "--sensors"      --image "$tmp/fake.elf" --sensors gps
expect_error fsmc-pil "imu image, state config" "flies on sensors \"imu\" but the configuration's sensors is \"state\" (give --sensors imu" --image "$tmp/imu.elf" --out "$tmp/pil"
help         fsmc-pil

# ---- fsmc-batch (no CAN interface) ------------------------------------------------------------
expect_error fsmc-batch "unknown option"        "--bogus"        --out "$tmp/b" --bogus
expect_error fsmc-batch "missing value"         "--out"          --out
expect_error fsmc-batch "no output folder"      "--out"
expect_error fsmc-batch "non-numeric seeds"     "'many' is not a whole number" --out "$tmp/b" --seeds many
expect_error fsmc-batch "seeds out of range"    "0 is outside"   --out "$tmp/b" --seeds 0
expect_error fsmc-batch "negative threads"      "--threads: -1 is negative" --out "$tmp/b" --threads -1
expect_error fsmc-batch "bad controller"        "--controller"   --out "$tmp/b" --controller lqr
expect_error fsmc-batch "missing config file"   "nope"           --out "$tmp/b" --config "$nope.json"
expect_error fsmc-batch "config is a directory" "adir"           --out "$tmp/b" --config "$dir"
expect_error fsmc-batch "malformed JSON"        "not valid JSON" --out "$tmp/b" --config "$tmp/broken.json"
expect_error fsmc-batch "unwritable output"     "cannot create $ro" --out "$ro" --seeds 1 --controller fsmc --mismatch 0 --threads 1
help         fsmc-batch
[ ! -e "$tmp/b" ] || fail "fsmc-batch / a rejected run left $tmp/b"

# ---- good input: a short run writes its three files; --print-config prints JSON that feeds back.
if "$sil" -q --duration 0.05 --out "$tmp/ok" && [ -s "$tmp/ok/config.json" ] \
   && [ -s "$tmp/ok/trajectory.csv" ] && [ -s "$tmp/ok/summary.json" ] \
   && [ "$(wc -l <"$tmp/ok/trajectory.csv")" -eq 51 ]; then ok "fsmc-sil / a good short run"; else
  fail "fsmc-sil / a good short run"; fi
if "$sil" --print-config --seed 5 >"$tmp/printed.json" && "$sil" -q --config "$tmp/printed.json" \
   --duration 0.01 --out "$tmp/ok2" && grep -q '"seed": 5' "$tmp/ok2/config.json"; then
  ok "fsmc-sil / --print-config round trip"; else fail "fsmc-sil / --print-config round trip"; fi
# --schedule: the t = 0 line is the start target, the rest the setpoints; the run reports the step.
if "$sil" --schedule "$tmp/good.sched" --duration 0.05 --out "$tmp/sched" >"$tmp/sched.out" \
   && grep -q '"setpoints": \[' "$tmp/sched/config.json" && grep -q 'step at 0.020 s' "$tmp/sched.out" \
   && python3 -c "import json,sys; c=json.load(open(sys.argv[1])); sys.exit(c['setpoints']!=[[0.02,-0.2,0.1,0.5]] or c['target']!=[0.3,0.7,1.2])" "$tmp/sched/config.json"; then
  ok "fsmc-sil / --schedule"; else fail "fsmc-sil / --schedule"; cat "$tmp/sched.out"; fi
# --controller pid (the cascaded PID), in float and Q16: the run says which law flew, and rolls.
for num in float q16; do
  if "$sil" -q --controller pid --numeric "$num" --duration 0.5 --out "$tmp/pid_$num" \
     && grep -q '"controller": "pid"' "$tmp/pid_$num/config.json" \
     && grep -q '"pid.rate_p"\|"pid": ' "$tmp/pid_$num/config.json" \
     && [ "$(wc -l <"$tmp/pid_$num/trajectory.csv")" -eq 501 ]; then ok "fsmc-sil / --controller pid ($num)"; else
    fail "fsmc-sil / --controller pid ($num)"; fi
done
expect_error fsmc-sil "PID yaw weight above 1" "pid.yaw_weight" --controller pid --out "$tmp/x" --config "$tmp/yaw_weight.json"
# fsmc-send --print with a good target prints one cansend frame.
if "$bin/fsmc-send" --print --counter 1 --target 0.3 0.7 1.2 2>/dev/null | grep -qE '^120#[0-9A-F]{16}$'; then
  ok "fsmc-send / --print a good target"; else fail "fsmc-send / --print a good target"; fi
# fsmc-log --decode of a good log.
if "$bin/fsmc-log" --decode "$tmp/good.log" --csv "$tmp/good.csv" -q && [ -s "$tmp/good.csv" ]; then
  ok "fsmc-log / --decode a good log"; else fail "fsmc-log / --decode a good log"; fi

cli_summary
