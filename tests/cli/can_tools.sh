#!/usr/bin/env bash
# The CAN tools on this host (no vcan needed): bad input gives one clear error line and a non-zero
# exit (lib.sh's expect_error: no crash, no hang, nothing on stdout); fsmc-send --print builds the documented protected frames; fsmc-log decodes an fsmc-sil
# bus.log offline and finds every frame good; python-can reads that bus.log.
set -u
src=$(cd "$2" && pwd)
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
bin=$CLI_BIN

# A missing interface, or (this build machine) a kernel without CAN: one sentence that says what
# to do — "no CAN interface 'vcan9' (create it: ...)" or "this kernel has no SocketCAN support ...".
expect_error fsmc-fc    "no CAN interface"    "CAN" --can vcan9
expect_error fsmc-plant "no CAN interface"    "CAN" --can vcan9 --out "$tmp/x"
expect_error fsmc-send  "no CAN interface"    "CAN" --can vcan9 --target 0 0 0
expect_error fsmc-log   "no CAN interface"    "CAN" --can vcan9 --out "$tmp/x.log"
# Bad options and bad files.
expect_error fsmc-fc    "bad mode"            "--mode" --can vcan0 --mode fast
expect_error fsmc-plant "no output file"      "--out" --can vcan0
expect_error fsmc-send  "nothing to send"     "nothing to send" --can vcan0
expect_error fsmc-send  "pitch beyond limit"  "pitch" --print --target 0 1.6 0
expect_error fsmc-send  "NaN target"          "finite" --print --target 0 nan 0
# The alive counters' state file cannot be written: one line before anything is sent or printed.
XDG_RUNTIME_DIR="$tmp/no-such-dir" expect_error fsmc-send "unwritable counter file" "cannot write" --print --target 0 0 0
printf '0 0.1 0.2 0.3\n1.0 0.1 0.2\n' >"$tmp/sched.txt"
expect_error fsmc-send  "schedule short line" "sched.txt:2" --can vcan0 --schedule "$tmp/sched.txt"
printf '1 0 0 0\n0.5 0 0 0\n' >"$tmp/sched2.txt"
expect_error fsmc-send  "schedule decreasing" "must not decrease" --can vcan0 --schedule "$tmp/sched2.txt"
printf '(0000000000.000000) vcan0 100#00\n(0000000000.001000) vcan0 10X#00\n' >"$tmp/bad.log"
expect_error fsmc-log   "bad log line"        "bad.log:2" --decode "$tmp/bad.log"
expect_error fsmc-log   "CSV but no input"    "--can" --csv "$tmp/x.csv"

# fsmc-send --print: the documented frames (docs/can-protocol.md), CRC included.
[ "$("$bin/fsmc-send" --print --counter 3 --target 0.1 -0.2 0.5)" = "120#E80330F88813039D" ] && ok \
  || fail "fsmc-send --print --target frame"
arm=$("$bin/fsmc-send" --print --counter 0 --arm)
echo "$arm" | grep -qE '^080#01000000000000[0-9A-F]{2}$' && ok || fail "fsmc-send --print --arm: $arm"

# An fsmc-sil run over CAN frames: its bus.log decodes offline with no error and no loss.
"$bin/fsmc-sil" -q --transport can --duration 0.5 --out "$tmp/run" || fail "fsmc-sil --transport can"
if "$bin/fsmc-log" --decode "$tmp/run/bus.log" --csv "$tmp/run/bus.csv" >"$tmp/decode.txt"; then ok; else fail "fsmc-log --decode"; fi
# 0.5 s: 3 x 500 sensor/command frames, 3 x 50 telemetry, 5 x 5 status (FC_STATUS, FC_E2E, FC_HEALTH,
# FC_CAN, FC_TARGET) and the FC_TARGET of the first tick.
grep -q "^fsmc-log: 1676 frames, 0 of unknown IDs" "$tmp/decode.txt" && ok || { fail "frame count"; cat "$tmp/decode.txt"; }
grep -qE "lost \(alive counter\) [1-9]|wrong crc [1-9]" "$tmp/decode.txt" && fail "losses or CRC errors in a clean log" || ok
# CSV: a row per signal; 500 MOMENT_CMD frames x (3 moments + 3 flags + counter + CRC) rows.
[ "$(grep -c ',MOMENT_CMD,' "$tmp/run/bus.csv")" -eq 4000 ] && ok || fail "MOMENT_CMD rows in the CSV: $(grep -c ',MOMENT_CMD,' "$tmp/run/bus.csv")"
# python-can reads the run's bus.log.
if bash "$src/tests/cli/python_can_reads_log.sh" "$tmp/run/bus.log" >"$tmp/py.txt" 2>&1; then ok; else fail "python-can on bus.log"; tail -3 "$tmp/py.txt"; fi

cli_summary
