# cansend changes the FC's target: a SETPOINT frame built by fsmc-send --print and sent with the
# standard cansend reaches the FC during a run; the FC reports the new target and the
# vehicle ends there. A frame with a wrong CRC sent the same way is rejected and counted.
set -u
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
work=$(mktemp -d)

fsmc-fc --can vcan0 --arm -q --idle-exit-ms 2000 --stats "$work/fc.json" &
fc=$!
sleep 0.5
# The vehicle paced in real time (the FC ticks on each of its samples), so the setpoint sent at
# 0.5 s wall arrives at about 0.5 s of flight on any machine, fast or emulated.
fsmc-plant --can vcan0 --mode realtime --duration 6 -q --out "$work/plant" &
plant=$!
sleep 0.5
good=$(fsmc-send --print --counter 3 --target 0.1 -0.2 0.5)
badcrc=$(echo "$good" | sed 's/..$/00/')
[ "$badcrc" != "$good" ] || badcrc=$(echo "$good" | sed 's/..$/01/')
cansend vcan0 "$badcrc"
cansend vcan0 "$good"
echo "sent with cansend: $good (and $badcrc with a wrong CRC)"
wait "$plant" || bad "fsmc-plant"
wait "$fc" || bad "fsmc-fc"

tgt=$(tr -d ' \n' <"$work/fc.json" | sed 's/.*"target":\[\([^]]*\)\].*/\1/')
echo "$tgt" | awk -F, '{ d = ($1-0.1)*($1-0.1) + ($2+0.2)*($2+0.2) + ($3-0.5)*($3-0.5); exit !(d < 1e-12) }' \
  && ok "the FC's target is the cansend one ($tgt)" || bad "FC target not changed ($tgt)"
grep -q '"setpoints_accepted": 1' "$work/fc.json" && ok "one setpoint accepted" || bad "setpoints_accepted != 1"
# the SETPOINT block of the e2e counters: one wrong CRC
tr -d ' \n' <"$work/fc.json" | grep -q '"setpoint":{[^}]*"wrong_crc":1' && ok "the corrupted frame was rejected and counted" \
  || bad "the wrong-CRC SETPOINT was not counted"
last=$(tail -n 1 "$work/plant/trajectory.csv")
phi=$(echo "$last" | cut -d, -f2); theta=$(echo "$last" | cut -d, -f3); psi=$(echo "$last" | cut -d, -f4)
awk -v a="$phi" -v b="$theta" -v c="$psi" 'BEGIN { e = (a-0.1)*(a-0.1) + (b+0.2)*(b+0.2) + (c-0.5)*(c-0.5); exit !(e < 1e-4) }' \
  && ok "the vehicle ended at the new target ($phi $theta $psi)" || bad "the vehicle is not at the new target ($phi $theta $psi)"
# The trajectory's reference columns are the target the FC flies (FC_TARGET), not the vehicle's
# configured one: the first row has the configured 0.3 0.7 1.2, the last the cansend target, and
# the switch is one step, taken the step the FC's commands changed.
awk -F, 'NR == 2 { first = $8 "," $9 "," $10 } END { last = $8 "," $9 "," $10; print first; print last }' \
  "$work/plant/trajectory.csv" >"$work/refs.txt"
[ "$(sed -n 1p "$work/refs.txt")" = "0.3,0.7,1.2" ] && ok "the first row's reference is the configured target" \
  || bad "first reference $(sed -n 1p "$work/refs.txt")"
[ "$(sed -n 2p "$work/refs.txt")" = "0.1,-0.2,0.5" ] && ok "the last row's reference is the target the FC flies" \
  || bad "last reference $(sed -n 2p "$work/refs.txt") (the FC flies 0.1 -0.2 0.5)"
changes=$(awk -F, 'NR > 2 && ($8 "," $9 "," $10) != prev { n++ } { prev = $8 "," $9 "," $10 } END { print n + 0 }' \
  "$work/plant/trajectory.csv")
[ "$changes" = 1 ] && ok "the reference changed once" || bad "the reference changed $changes times"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
