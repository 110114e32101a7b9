# DroneCAN: the FC as the bus's node ID allocator, driven by cansend. fsmc-fc --protocol dronecan on
# vcan0 with --node-table; cansend plays an anonymous node's three requests of the specification's
# example (unique ID 44c08b635e05f4bc1096df11a8ba5447, no preferred ID: stages of 6, 6 and 4 bytes);
# candump sees the FC's three answers (priority 30, from node 10), the last with node ID 125, and
# the table file holds the entry when fsmc-fc has exited. POSIX sh (busybox in the VM). Prints
# "N passed, M failed" last.
set -u
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
work=$(mktemp -d)

candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --protocol dronecan --duration 1.6 -q --node-table "$work/nodes" --stats "$work/fc.json" &
fc=$!
sleep 0.4
cansend vcan0 1EEE8100#0144C08B635E05C0  # stage 1: node_id 0, first part, unique ID bytes 0..5
sleep 0.1
cansend vcan0 1EEE8100#00F4BC1096DF11C1  # stage 2: bytes 6..11
sleep 0.1
cansend vcan0 1EEE8100#00A8BA5447C2      # stage 3: bytes 12..15
wait "$fc" || bad "fsmc-fc exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null

# The answers: the unique ID received so far, then all 16 bytes with the allocated ID.
grep ' 1E00010A#' "$work/dump.txt" | sed 's/.*#//' >"$work/answers.txt"
want='0044C08B635E05C0
05B00044C08B6381
5E05F4BC1096DF21
1141
29BAFA44C08B6382
5E05F4BC1096DF22
11A8BA544742'
if [ "$(cat "$work/answers.txt")" = "$want" ]; then
  ok "the FC's three answers, frame for frame (the last: node ID 125, FA = 125 << 1)"
else
  bad "answers: $(tr '\n' ' ' <"$work/answers.txt") (want $(echo "$want" | tr '\n' ' '))"
fi
if grep -q '^44c08b635e05f4bc1096df11a8ba5447 125$' "$work/nodes" 2>/dev/null; then
  ok "--node-table holds the allocation: $(grep -v '^#' "$work/nodes")"
else
  bad "node table: $(cat "$work/nodes" 2>/dev/null || echo missing)"
fi
grep -q '"allocations": 1' "$work/fc.json" && ok "stats: one allocation" || bad "stats: $(grep -A6 '"allocator"' "$work/fc.json")"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
