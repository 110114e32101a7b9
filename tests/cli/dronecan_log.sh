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
grep -q "refused: malformed 1, unknown type 1, missing start 1, bad toggle 0, wrong transfer id 1, crc mismatch 0, overlong 0, no slot 0, not for us 0$" "$tmp/sum.txt" && ok \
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
# 5 + 5 + 9 + 4 + 11 + 1 + 4 + 1 rows and the header.
[ "$(wc -l <"$tmp/bus.csv")" -eq 41 ] && ok || fail "CSV rows: $(wc -l <"$tmp/bus.csv")"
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
