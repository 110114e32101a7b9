#!/usr/bin/env bash
# DroneCAN from the command line: fsmc-send --protocol dronecan --print gives the frames of
# docs/dronecan.md's test vectors (an independent implementation's) bit for bit, in cansend
# syntax with 8-digit IDs; bad requests get one error line; fsmc-sil --print-bus-load and the
# refusal of a DroneCAN bus above 60 %.
# Usage: dronecan_tools.sh BIN_DIR
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
send="$CLI_BIN/fsmc-send"

expect_frames() {  # expect_frames WHAT EXPECTED ARGS...
  local what="$1" want="$2"; shift 2
  local got
  got=$("$send" --protocol dronecan --print "$@" 2>&1 | tr '\n' ' ')
  if [ "$got" = "$want " ]; then ok "$what"; else fail "$what: got '$got', want '$want'"; fi
}
expect_frames "GetSet vector (index 0, real 5.0, fsmc.lambda_x; 127 -> 10, ID 2)" \
  "180B8AFF#F79600020000A082 180B8AFF#4066736D632E6C22 180B8AFF#616D6264615F7842" \
  --param fsmc.lambda_x --set 5 --transfer-id 2
expect_frames "ArmingStatus vector (FULLY_ARMED, node 30, ID 0)" "10044C1E#FFC0" --arm --source 30 --transfer-id 0
# A read by index: index 6 as uint13 (06, then 5 bits 0), union tag 0 (empty), no name: one frame.
expect_frames "GetSet read by index 6" "180B8AFF#0600C3" --param '#6' --transfer-id 3
# fsmc.AttitudeTarget 0.3 0.7 1.2: float32 little-endian, 12 bytes + CRC: two frames.
got=$("$send" --protocol dronecan --print --target 0.3 0.7 1.2 --transfer-id 0 | wc -l)
[ "$got" = 2 ] && ok "AttitudeTarget is two frames" || fail "AttitudeTarget frames: $got"
first=$("$send" --protocol dronecan --print --target 0.3 0.7 1.2 --transfer-id 0 | head -n 1)
case "$first" in 1050F07F#????9A99993E33??) ok "AttitudeTarget ID 20720 from node 127, float32 0.3 after the CRC ($first)" ;;
  *) fail "AttitudeTarget first frame $first" ;; esac

expect_error fsmc-send "dronecan with nothing to send" "nothing to send" --protocol dronecan --print
# fsmc-fc's allocation table (--node-table): a broken line or a directory is one error line, before the bus.
printf '# a table\nzz 3\n' > "$tmp/bad.nodes"
expect_error fsmc-fc "a broken node table" "node table $tmp/bad.nodes line 2: expected '<32 hex digits of unique ID> <node ID 1..127>'" \
  --protocol dronecan --node-table "$tmp/bad.nodes" --can vcan-none0
expect_error fsmc-fc "a node table that is a directory" "node table $tmp is a directory" \
  --protocol dronecan --node-table "$tmp" --can vcan-none0
expect_error fsmc-send "dronecan --set without --param" "--param" --protocol dronecan --print --set 1
expect_error fsmc-send "a name longer than 92" "92 characters" --protocol dronecan --print --param "$(printf 'x%.0s' $(seq 93))"
expect_error fsmc-send "index past 8191" "8191" --protocol dronecan --print --param '#9000'
expect_error fsmc-send "--param on the fsmc protocol" "dronecan" --print --param fsmc.delta
expect_error fsmc-send "dronecan --schedule" "one --target" --protocol dronecan --print --schedule /dev/null
expect_error fsmc-send "a transfer ID past 31" "" --protocol dronecan --print --arm --transfer-id 32

load=$("$CLI_BIN/fsmc-sil" --protocol dronecan --print-bus-load | tail -n 1)
case "$load" in *"58.0 %"*) ok "bus load of the default DroneCAN run: $load" ;; *) fail "bus load line: $load" ;; esac
expect_error fsmc-sil "DroneCAN at 1 kHz" "above 60 %" --protocol dronecan --dt 0.001 --out "$tmp/x"
expect_error fsmc-sil "DroneCAN on transport hal" "transport" --protocol dronecan --transport hal --out "$tmp/x"
cli_summary
