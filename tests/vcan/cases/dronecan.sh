# DroneCAN over vcan0. (1) The paper's scenario with fsmc-fc and fsmc-plant as two DroneCAN nodes,
# and with both in one fsmc-sil --bus vcan0, gives a trajectory.csv byte-identical to the
# in-process DroneCAN run. (2) The standard tools talk
# to a running fsmc-fc: cansend of dronecan.md's GetNodeInfo and GetSet request vectors gets the
# responses (seen with candump), and fsmc-send reads, writes and is refused a parameter write.
# POSIX sh (busybox in the VM). Prints "N passed, M failed" last.
set -u
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
work=$(mktemp -d)
dur=${FSMC_VCAN_DURATION:-2}

fsmc-sil --protocol dronecan --duration "$dur" -q --out "$work/inproc" || bad "in-process DroneCAN run"
fsmc-fc --can vcan0 --protocol dronecan --arm -q --idle-exit-ms 2000 --stats "$work/fc.json" &
fc=$!
sleep 0.5
fsmc-plant --can vcan0 --protocol dronecan --duration "$dur" -q --out "$work/twoproc" || bad "fsmc-plant --protocol dronecan"
wait "$fc" || bad "fsmc-fc --protocol dronecan exit status"
if cmp "$work/inproc/trajectory.csv" "$work/twoproc/trajectory.csv"; then
  ok "two DroneCAN nodes over vcan0: trajectory.csv byte-identical to the in-process run ($(wc -l <"$work/twoproc/trajectory.csv") lines)"
else
  bad "the two-process DroneCAN trajectory differs from the in-process one"
fi
tr -d ' \n' <"$work/fc.json" | grep -q '"crc_mismatch":0' && ok "no transfer CRC errors at the FC" || bad "CRC errors at the FC"
# (1a) The same two nodes in one process over vcan0 (fsmc-sil --bus: the one runner over the
# DroneCAN profile, each node on its own socket with the profile's filters): the same trajectory.
fsmc-sil --bus vcan0 --protocol dronecan --duration "$dur" -q --out "$work/bus" || bad "fsmc-sil --bus vcan0 --protocol dronecan"
if cmp "$work/inproc/trajectory.csv" "$work/bus/trajectory.csv"; then
  ok "fsmc-sil --bus vcan0 --protocol dronecan: trajectory.csv byte-identical to the in-process run"
else
  bad "the --bus DroneCAN trajectory differs from the in-process one"
fi

# (1b) A parameter written while flying: a longer run with fsmc.epsilon_x = 2 written by fsmc-send
# 0.3 s (wall) after the vehicle starts, against the untouched in-process run of the same length
# (byte-identical to two processes, as just shown). The trajectory equals it up to the tick the
# write took effect and differs from there on; the FC's stats show the one write, nothing else.
long=8
fsmc-sil --protocol dronecan --duration "$long" -q --out "$work/untouched" || bad "in-process $long s run"
fsmc-fc --can vcan0 --protocol dronecan --arm -q --idle-exit-ms 2000 --stats "$work/fc3.json" &
fc=$!
sleep 0.5
fsmc-plant --can vcan0 --protocol dronecan --duration "$long" -q --out "$work/tuned" &
plant=$!
sleep 0.3
fsmc-send --protocol dronecan --can vcan0 --param fsmc.epsilon_x --set 2 >"$work/write.txt" 2>&1 || bad "in-flight write: $(cat "$work/write.txt")"
wait "$plant" || bad "fsmc-plant (tuned run)"
wait "$fc" || bad "fsmc-fc (tuned run)"
if [ -f "$work/tuned/trajectory.csv" ]; then
  diverge=$(awk 'NR==FNR { a[FNR] = $0; next } a[FNR] != $0 { print FNR; exit }' "$work/untouched/trajectory.csv" "$work/tuned/trajectory.csv")
  lines=$(wc -l <"$work/tuned/trajectory.csv")
  if [ -n "$diverge" ] && [ "$diverge" -gt 2 ]; then
    # From the first differing row on, the two runs do not meet again (the law flies another epsilon).
    same_after=$(awk -v d="$diverge" 'NR==FNR { a[FNR] = $0; next } FNR > d && a[FNR] == $0 { n++ } END { print n + 0 }' \
      "$work/untouched/trajectory.csv" "$work/tuned/trajectory.csv")
    ok "written in flight: rows 1..$((diverge - 1)) of $lines identical to the untouched run, row $diverge on differ ($same_after equal rows after)"
    [ "$same_after" -eq 0 ] && ok "no row after the write equals the untouched run's" || bad "$same_after rows after the write equal the untouched run's"
  else
    bad "the in-flight write did not change the trajectory (first difference: '${diverge:-none}')"
  fi
fi
tr -d ' \n' <"$work/fc3.json" | grep -q '"writes":1,"writes_refused":0' && ok "the FC counted exactly one write" \
  || bad "FC parameter counters: $(tr -d ' \n' <"$work/fc3.json" | sed 's/.*"params":\({[^}]*}\).*/\1/')"
tr -d ' \n' <"$work/fc3.json" | grep -q '"lambda":\[5.0,5.0,5.0\]' && ok "lambda untouched" || bad "lambda changed"

# (2) Services of an idle FC (no vehicle): the standard tools.
fsmc-fc --can vcan0 --protocol dronecan --duration 6 -q --stats "$work/fc2.json" &
fc=$!
candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.5
cansend vcan0 18018AFF#C9  # GetNodeInfo request, 127 -> 10, transfer ID 9
sleep 0.3
for f in 180B8AFF#F79600020000A082 180B8AFF#4066736D632E6C22 180B8AFF#616D6264615F7842; do cansend vcan0 "$f"; done
sleep 0.3
read1=$(fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x 2>&1) || bad "fsmc-send read: $read1"
write1=$(fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x --set 6 2>&1) || bad "fsmc-send write: $write1"
refused=$(fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x --set -1 2>&1) && bad "a refused write exited 0"
read2=$(fsmc-send --protocol dronecan --can vcan0 --param '#6' 2>&1) || bad "fsmc-send read by index: $read2"
sleep 0.3
kill "$dump" 2>/dev/null
wait "$fc" || bad "idle fsmc-fc exit status"

# GetNodeInfo response: 10 -> 127, service 1, the request's transfer ID 9 in every tail byte.
first=$(grep -m1 ' 18017F8A#' "$work/dump.txt" | sed 's/.*#//')
n=$(grep -c ' 18017F8A#' "$work/dump.txt")
case "$first" in *89) ok "GetNodeInfo answered with $n frames from node 10 (first $first, tail: start, ID 9)" ;;
  *) bad "no GetNodeInfo response (first '$first')" ;; esac
# The name "org.fsmc.fc" is in the payload: 6f 72 67 2e 66 73 6d 63 2e 66 63, cut by tail bytes.
grep ' 18017F8A#' "$work/dump.txt" | sed 's/.*#//; s/..$//' | tr -d '\n' | grep -qi '6F72672E66736D632E6663' \
  && ok "its name is org.fsmc.fc" || bad "the GetNodeInfo response has no name org.fsmc.fc"
gs=$(grep -c ' 180B7F8A#' "$work/dump.txt")
[ "$gs" -ge 1 ] && ok "the GetSet vector (write 5.0 to fsmc.lambda_x) answered ($gs response frames seen in all)" || bad "no GetSet response"
case "$read1" in "fsmc.lambda_x = 5 (default 5, min 0, max none)") ok "read: $read1" ;; *) bad "read: $read1" ;; esac
case "$write1" in "fsmc.lambda_x = 6 "*) ok "write: $write1" ;; *) bad "write: $write1" ;; esac
case "$refused" in *"refused fsmc.lambda_x"*"keeps 6"*) ok "refused write: $(echo "$refused" | tail -n 1)" ;;
  *) bad "refused write: $refused" ;; esac
case "$read2" in "fsmc.delta = 0.1"*) ok "read by index: $read2" ;; *) bad "read by index: $read2" ;; esac
tr -d ' \n' <"$work/fc2.json" | grep -q '"writes":2,"writes_refused":1' && ok "the FC counted 2 writes and 1 refusal" \
  || bad "FC parameter counters: $(tr -d ' \n' <"$work/fc2.json" | sed 's/.*"params":\({[^}]*}\).*/\1/')"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
