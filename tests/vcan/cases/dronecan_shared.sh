# DroneCAN: the FC on a shared bus, driven by cansend. fsmc-fc --protocol dronecan on vcan0 with no
# AHRS: candump sees NodeStatus at 1 Hz (INITIALIZATION, uptime 1, 2, 3), SafetyState and
# ArmingStatus at 2 Hz; an ArmingStatus FULLY_ARMED from node 30 (not a command source) is refused
# (the FC's ArmingStatus stays 0), the same from node 127 (the ground station) arms it (ArmingStatus
# 255, SafetyState SAFETY_OFF 255). Then the parameter rules: with a saved fsmc.lambda_x of 6
# (--params), GetSet says value 6, default 5; ERASE and RestartNode (cansend) return it to 5 and
# remove the file. POSIX sh (busybox in the VM). Prints "N passed, M failed" last.
set -u
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
work=$(mktemp -d)

candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --protocol dronecan --duration 3.4 -q --stats "$work/fc.json" &
fc=$!
sleep 1.2
cansend vcan0 10044C1E#FFC0  # ArmingStatus FULLY_ARMED from node 30, transfer ID 0
sleep 1.0
cansend vcan0 10044C7F#FFC0  # the same from node 127
wait "$fc" || bad "fsmc-fc exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null

# candump -L: "(seconds.micros) vcan0 ID#DATA".
grep ' 1001550A#' "$work/dump.txt" >"$work/status.txt"
n=$(wc -l <"$work/status.txt")
[ "$n" -eq 3 ] && ok "three NodeStatus in 3.4 s" || bad "$n NodeStatus in 3.4 s (want 3): $(cat "$work/status.txt")"
# Uptime 1, 2, 3 (little-endian), health OK, mode INITIALIZATION (byte 4: 0x08), sub_mode 0.
exp=1
while read -r ts _ frame; do
  data=${frame#*#}
  want=$(printf '0%d000000080000' "$exp")
  case "$data" in
    "$want"*) ok "NodeStatus $exp: uptime $exp s, INITIALIZATION, health OK ($frame)" ;;
    *) bad "NodeStatus $exp: $frame (want data $want..)" ;;
  esac
  exp=$((exp + 1))
done <"$work/status.txt"
# 1 Hz: consecutive NodeStatus 1.0 s apart within 30 ms (the FC polls at least every 10 ms).
awk -F'[()]' '{ print $2 }' "$work/status.txt" | awk 'NR > 1 { d = $1 - p; if (d < 0.97 || d > 1.03) bad++ } { p = $1 } END { exit bad > 0 }' \
  && ok "NodeStatus at 1 Hz (each 1.0 s after the last, within 30 ms)" \
  || bad "NodeStatus intervals: $(awk -F'[()]' '{ print $2 }' "$work/status.txt" | tr '\n' ' ')"

# The FC's ArmingStatus (10044C0A) and SafetyState (104E200A) around the two requests.
t30=$(grep ' 10044C1E#' "$work/dump.txt" | head -1 | awk -F'[()]' '{ print $2 }')
t127=$(grep ' 10044C7F#' "$work/dump.txt" | head -1 | awk -F'[()]' '{ print $2 }')
if [ -z "$t30" ] || [ -z "$t127" ]; then
  bad "candump did not see the two cansend frames"
else
  armedBefore=$(grep ' 10044C0A#' "$work/dump.txt" | awk -F'[()]' -v t="$t127" '$2 < t' | grep -c '#FF')
  disarmedAfter30=$(grep ' 10044C0A#' "$work/dump.txt" | awk -F'[()]' -v a="$t30" -v b="$t127" '$2 > a && $2 < b' | grep -c '#00')
  armedAfter=$(grep ' 10044C0A#' "$work/dump.txt" | awk -F'[()]' -v t="$t127" '$2 > t' | grep -c '#FF')
  notArmedAfter=$(grep ' 10044C0A#' "$work/dump.txt" | awk -F'[()]' -v t="$t127" '$2 > t' | grep -vc '#FF')
  [ "$armedBefore" -eq 0 ] && [ "$disarmedAfter30" -ge 1 ] \
    && ok "node 30's ArmingStatus refused: the FC's ArmingStatus stays 0 ($disarmedAfter30 after it)" \
    || bad "after node 30: $armedBefore armed, $disarmedAfter30 disarmed ArmingStatus before node 127's"
  [ "$armedAfter" -ge 1 ] && [ "$notArmedAfter" -eq 0 ] \
    && ok "node 127's ArmingStatus armed the FC: ArmingStatus 255 ($armedAfter after it)" \
    || bad "after node 127: $armedAfter armed, $notArmedAfter not"
  safeOffAfter=$(grep ' 104E200A#' "$work/dump.txt" | awk -F'[()]' -v t="$t127" '$2 > t' | grep -c '#FF')
  safeOffBefore=$(grep ' 104E200A#' "$work/dump.txt" | awk -F'[()]' -v t="$t127" '$2 < t' | grep -c '#FF')
  [ "$safeOffAfter" -ge 1 ] && [ "$safeOffBefore" -eq 0 ] \
    && ok "SafetyState SAFETY_OFF (255) only once armed ($safeOffAfter)" \
    || bad "SafetyState: $safeOffBefore SAFETY_OFF before arming, $safeOffAfter after"
fi
# At the start, then at 2 Hz, and at once when node 127's request arms the FC (the next half a
# second after that one): eight in 3.4 s, nine when the last falls just inside.
na=$(grep -c ' 10044C0A#' "$work/dump.txt")
[ "$na" -ge 8 ] && [ "$na" -le 9 ] && ok "$na ArmingStatus in 3.4 s (at the start, 2 Hz, and at the arming)" || bad "$na ArmingStatus in 3.4 s (want 8 or 9)"
tr -d ' \n' <"$work/fc.json" | grep -q '"refused_source":1' && ok "the FC counted one refused ArmingStatus" \
  || bad "stats: $(tr -d ' \n' <"$work/fc.json" | sed 's/.*"arming":\({[^}]*}\).*/\1/')"

# The defaults: a saved value is the value, not the default; ERASE then RestartNode return to the default.
printf '{"lambda": [6, 5, 5]}\n' >"$work/params.json"
fsmc-fc --can vcan0 --protocol dronecan --params "$work/params.json" --duration 2.5 -q &
fc=$!
sleep 0.5
got=$(fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x 2>&1)
case "$got" in
  *"fsmc.lambda_x = 6 (default 5,"*) ok "saved value 6, default 5: $got" ;;
  *) bad "read with a saved value: $got" ;;
esac
cansend vcan0 180A8AFF#01000000000000C0  # param.ExecuteOpcode ERASE, 127 -> 10
sleep 0.2
cansend vcan0 18058AFF#1E1B55CEACC0      # RestartNode with the magic number, 127 -> 10
sleep 0.3
got=$(fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x 2>&1)
case "$got" in
  *"fsmc.lambda_x = 5 (default 5,"*) ok "after ERASE and RestartNode: $got" ;;
  *) bad "after ERASE and RestartNode: $got" ;;
esac
[ -f "$work/params.json" ] && bad "ERASE left the saved parameters" || ok "ERASE removed the saved parameters"
wait "$fc" || bad "fsmc-fc (--params) exit status"

rm -rf "$work"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
