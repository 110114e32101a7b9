#!/usr/bin/env bash
# fsmc-log --protocol dronecan, offline (--decode, no CAN interface needed): the frames of the
# independent vectors (docs/dronecan.md, "Test vectors"; messages from nodes 10, 20, 30 and the
# service requests of node 127 to node 10, none addressed to the logger) plus four bad frames are
# reassembled promiscuously, every transfer is written to the CSV field by field, and the refused
# frames are counted by reason. Then an fsmc-sil DroneCAN run's bus.log: nothing refused.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
bin=$CLI_BIN

cat >"$tmp/bus.log" <<'LOG'
(0000000001.000000) vcan0 0801550A#0C000000003412C3
(0000000001.000100) vcan0 0801550A#0C000000003412C3
(0000000001.000200) vcan0 123#0011
(0000000001.000300) vcan0 0803E70A#00C0
(0000000001.001000) vcan0 1001550A#70110100550000DF
(0000000001.002000) vcan0 0803F20A#D3C60002742A0185
(0000000001.002100) vcan0 0803F20A#02512F02027EB065
(0000000001.003000) vcan0 0804060A#E80F407D4FBFDFC7
(0000000001.004000) vcan0 0803E814#4A74E80300000081
(0000000001.004100) vcan0 0803E814#0000662E6632CD21
(0000000001.004200) vcan0 0803E814#346A3B0000380001
(0000000001.004300) vcan0 0803E814#B4003C0000000021
(0000000001.004400) vcan0 0803E814#00E8C841
(0000000001.004500) vcan0 0803E814#0000662E6632CD21
(0000000001.005000) vcan0 10044C1E#FFC0
(0000000001.006000) vcan0 180B8AFF#F79600020000A082
(0000000001.006100) vcan0 180B8AFF#4066736D632E6C22
(0000000001.006200) vcan0 180B8AFF#616D6264615F7842
(0000000001.007000) vcan0 18018AFF#C9
LOG

if "$bin/fsmc-log" --protocol dronecan --decode "$tmp/bus.log" --csv "$tmp/bus.csv" >"$tmp/sum.txt" 2>"$tmp/err.txt"; then ok
else fail "fsmc-log --protocol dronecan --decode: $(cat "$tmp/err.txt")"; fi
# 19 frames: 15 of the 8 transfers; refused: a repeated NodeStatus (wrong transfer ID), a standard
# frame (malformed), data type 999 (unknown type), a continuation of the finished ahrs.Solution
# (missing start); nothing is "not for us".
grep -q "^fsmc-log: 19 frames (dronecan), 15 accepted, 4 refused, 8 transfers, 0 undecodable$" "$tmp/sum.txt" && ok \
  || { fail "dronecan summary"; cat "$tmp/sum.txt"; }
grep -q "refused: malformed 1, unknown type 1, missing start 1, bad toggle 0, wrong transfer id 1, crc mismatch 0, overlong 0, no slot 0, table full 0, not for us 0$" "$tmp/sum.txt" && ok \
  || { fail "refusals by reason"; cat "$tmp/sum.txt"; }
grep -qE "request uavcan.protocol.param.GetSet +transfers 1$" "$tmp/sum.txt" && ok || fail "GetSet counted"

row() { grep -qxF "$1" "$tmp/bus.csv" && ok || fail "CSV row missing: $1"; }
[ "$(head -1 "$tmp/bus.csv")" = "t,interface,source,destination,kind,type,transfer_id,field,value" ] && ok || fail "CSV header"
row "1.000000,vcan0,10,0,message,uavcan.protocol.NodeStatus,3,uptime_sec,12"
row "1.000000,vcan0,10,0,message,uavcan.protocol.NodeStatus,3,vendor_specific_status_code,4660"
row "1.001000,vcan0,10,0,message,uavcan.protocol.NodeStatus,31,mode,2"
row "1.002000,vcan0,10,0,message,uavcan.equipment.actuator.ArrayCommand,5,commands[2].actuator_id,2"
row "1.002000,vcan0,10,0,message,uavcan.equipment.actuator.ArrayCommand,5,commands[2].command_type,2"
row "1.003000,vcan0,10,0,message,uavcan.equipment.esc.RawCommand,7,cmd2,-300"
row "1.003000,vcan0,10,0,message,uavcan.equipment.esc.RawCommand,7,cmd3,8191"
row "1.004000,vcan0,20,0,message,uavcan.equipment.ahrs.Solution,1,timestamp_usec,1000"
row "1.004000,vcan0,20,0,message,uavcan.equipment.ahrs.Solution,1,angular_velocity.y,-0.25"
row "1.005000,vcan0,30,0,message,uavcan.equipment.safety.ArmingStatus,0,status,255"
row "1.006000,vcan0,127,10,request,uavcan.protocol.param.GetSet,2,name,fsmc.lambda_x"
row "1.006000,vcan0,127,10,request,uavcan.protocol.param.GetSet,2,value,5"
row "1.007000,vcan0,127,10,request,uavcan.protocol.GetNodeInfo,9,,"
row "1.005000,vcan0,30,0,message,uavcan.equipment.safety.ArmingStatus,0,status_name,FULLY_ARMED"
# 5 + 5 + 9 + 4 + 11 + 2 + 4 + 1 rows and the header.
[ "$(wc -l <"$tmp/bus.csv")" -eq 42 ] && ok || fail "CSV rows: $(wc -l <"$tmp/bus.csv")"
# The node table: every node that sent a well-formed frame (the repeated NodeStatus and the unknown
# type 999 count as node 10's frames; the standard frame is nobody's), its last NodeStatus.
line() { grep -qxF "$1" "$tmp/sum.txt" && ok || { fail "summary line missing: $1"; cat "$tmp/sum.txt"; }; }
line "  nodes seen: 4 (offline: no NodeStatus for more than 3 s)"
line "  node  10: frames 7, first 1.000000 s, last 1.003000 s; NodeStatus 2: health WARNING, mode MAINTENANCE, sub_mode 5, uptime 70000 s, vendor code 0x0000; silent > 3 s 0 times (longest gap 0.001000 s)"
line "  node  20: frames 6, first 1.004000 s, last 1.004500 s; no NodeStatus"
line "  node 127: frames 4, first 1.006000 s, last 1.007000 s; no NodeStatus"

# A node that falls silent: node 10's NodeStatus at 1 s and 5 s (a 4 s gap: one silence), then only
# node 20 until 9.1 s (node 10 offline at the end, silent 4.1 s).
cat >"$tmp/silent.log" <<'LOG'
(0000000001.000000) vcan0 0801550A#0C000000003412C3
(0000000005.000000) vcan0 0801550A#0C000000003412C4
(0000000009.100000) vcan0 08015514#09000000000000C0
LOG
"$bin/fsmc-log" --protocol dronecan --decode "$tmp/silent.log" >"$tmp/sum.txt" 2>"$tmp/err.txt" && ok || fail "silent.log: $(cat "$tmp/err.txt")"
line "  node  10: frames 2, first 1.000000 s, last 5.000000 s; NodeStatus 2: health OK, mode OPERATIONAL, sub_mode 0, uptime 12 s, vendor code 0x1234; silent > 3 s 1 times (longest gap 4.000000 s), offline at the end (silent 4.100000 s)"
line "  node  20: frames 1, first 9.100000 s, last 9.100000 s; NodeStatus 1: health OK, mode OPERATIONAL, sub_mode 0, uptime 9 s, vendor code 0x0000; silent > 3 s 0 times (longest gap 0.000000 s)"

# The vendor type at a configured ID: fsmc-send's AttitudeTarget frames (ID 20720 = 0x50F0) moved
# to 20780 (0x512C; the transfer CRC covers the signature and the payload, not the ID).
"$bin/fsmc-send" --protocol dronecan --print --target 0.3 0.7 1.2 --transfer-id 0 >"$tmp/att.txt" || fail "fsmc-send --print"
{ n=0; while read -r f; do echo "(0000000002.00000$n) vcan0 $f"; n=$((n + 1)); done <"$tmp/att.txt"; } >"$tmp/att_default.log"
sed 's/ 1050F07F#/ 10512C7F#/' "$tmp/att_default.log" >"$tmp/att_moved.log"
"$bin/fsmc-log" --protocol dronecan --decode "$tmp/att_default.log" --csv "$tmp/att.csv" >/dev/null && \
  grep -qxF "2.000000,vcan0,127,0,message,fsmc.AttitudeTarget,0,roll,0.300000012" "$tmp/att.csv" && ok || fail "AttitudeTarget at 20720"
"$bin/fsmc-log" --protocol dronecan --decode "$tmp/att_moved.log" --csv "$tmp/att.csv" >"$tmp/sum.txt" && \
  grep -q "unknown type 2," "$tmp/sum.txt" && [ "$(wc -l <"$tmp/att.csv")" -eq 1 ] && ok || fail "AttitudeTarget at 20780 without the option"
"$bin/fsmc-log" --protocol dronecan --decode "$tmp/att_moved.log" --csv "$tmp/att.csv" \
    --dronecan-type-id fsmc.AttitudeTarget=20780 >"$tmp/sum.txt" && \
  grep -qxF "2.000000,vcan0,127,0,message,fsmc.AttitudeTarget,0,yaw,1.20000005" "$tmp/att.csv" && \
  grep -qxF "  fsmc.AttitudeTarget decoded at data type ID 20780" "$tmp/sum.txt" && ok || fail "AttitudeTarget at 20780 with the option"
# Bad --dronecan-type-id: one error line, exit status 2.
expect_error --status 2 fsmc-log "type ID not a number" "the ID must be a message data type ID 0..65535" --protocol dronecan \
  --decode "$tmp/att_moved.log" --dronecan-type-id fsmc.AttitudeTarget=20x
expect_error --status 2 fsmc-log "type ID out of range" "the ID must be a message data type ID 0..65535" --protocol dronecan \
  --decode "$tmp/att_moved.log" --dronecan-type-id fsmc.AttitudeTarget=65536
expect_error --status 2 fsmc-log "type ID of another type" "20000 is ardupilot.indication.SafetyState's ID" --protocol dronecan \
  --decode "$tmp/att_moved.log" --dronecan-type-id fsmc.AttitudeTarget=20000
expect_error --status 2 fsmc-log "type not configurable" "want fsmc.AttitudeTarget=ID" --protocol dronecan \
  --decode "$tmp/att_moved.log" --dronecan-type-id uavcan.protocol.NodeStatus=342
expect_error --status 2 fsmc-log "type ID with the fsmc protocol" "--dronecan-type-id needs --protocol dronecan" \
  --decode "$tmp/att_moved.log" --dronecan-type-id fsmc.AttitudeTarget=20780
awk -F, 'NR > 1 && $6 ~ /ahrs/ && $8 == "orientation.w" { exit !($9 > 0.926 && $9 < 0.928) }' "$tmp/bus.csv" && ok \
  || fail "ahrs orientation.w"

# The default protocol (fsmc) still reads the same file (every frame of an unknown ID).
"$bin/fsmc-log" --decode "$tmp/bus.log" >"$tmp/fsmc.txt" && grep -q "^fsmc-log: 19 frames, 19 of unknown IDs" "$tmp/fsmc.txt" && ok \
  || fail "fsmc-log --decode (fsmc) on a DroneCAN log"
expect_error fsmc-log "bad protocol" "--protocol" --protocol can --decode "$tmp/bus.log"
expect_error fsmc-log "dronecan, no CAN interface" "CAN" --protocol dronecan --can vcan9 --out "$tmp/x.log"

# An fsmc-sil run with DroneCAN frames: its bus.log reassembles with no frame refused.
if "$bin/fsmc-sil" -q --transport can --protocol dronecan --duration 0.5 --out "$tmp/run"; then ok; else fail "fsmc-sil --protocol dronecan"; fi
"$bin/fsmc-log" --protocol dronecan --decode "$tmp/run/bus.log" --csv "$tmp/run/dc.csv" >"$tmp/run.txt" || fail "fsmc-log on the SIL's bus.log"
grep -qE "^fsmc-log: [1-9][0-9]* frames \(dronecan\), [1-9][0-9]* accepted, 0 refused, [1-9][0-9]* transfers, 0 undecodable$" "$tmp/run.txt" && ok \
  || { fail "SIL bus.log: refused or undecodable frames"; cat "$tmp/run.txt"; }
grep -q ",20,0,message,uavcan.equipment.ahrs.Solution," "$tmp/run/dc.csv" && grep -q ",message,uavcan.equipment.actuator.ArrayCommand," "$tmp/run/dc.csv" \
  && ok || fail "SIL bus.log: ahrs.Solution and ArrayCommand rows"

cli_summary
