# Raw sensor messages over vcan0 (config.json `sensors` "imu": the vehicle's IMU and magnetometer
# models, the FC's own estimator). (1) DroneCAN: fsmc-fc and fsmc-plant as two nodes, the AHRS
# sending ahrs.RawIMU (7 frames) every period (4 ms) and MagneticFieldStrength2 at mag.rate_hz: candump
# sees them, the FC's NodeStatus says OPERATIONAL with health OK, its commands reach the vehicle
# every step, and the trajectory is the in-process run's. (2) The same in the fsmc protocol
# (IMU_GYRO + IMU_ACCEL each tick, MAG at its rate, the FC's MOMENT_CMD). (3) The standard tools
# feed an FC with no vehicle: cansend of the encoders' frames (tests/test_board_raw_frames.cpp
# checks the vectors below against them) makes it tick once per IMU sample, and while it aligns it
# commands zero moments. POSIX sh (busybox in the VM). Prints "N passed, M failed" last.
set -u
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
work=$(mktemp -d)
dur=${FSMC_VCAN_DURATION:-2}
printf '{"sensors": "imu"}\n' >"$work/imu.json"
# DroneCAN on raw samples at 250 Hz, one RawIMU a tick: at 500 Hz RawIMU's seven frames break the
# bus's 60 % rule (docs/dronecan.md).
printf '{"sensors": "imu", "dt": 0.004}\n' >"$work/imu_dc.json"

# The cansend vectors (standard frames: 3 hex digits; DroneCAN's extended ones: 8). A level
# vehicle at rest: gyro (0.01, -0.02, 0.005) rad/s, specific force (0, 0, -9.80665) m/s^2, field
# (0.25, 0, 0.433) G. fsmc protocol, alive counters 0, 1, 2 (IMU_GYRO and IMU_ACCEL paired by it):
gyro0=112#0A00ECFF05000073
accel0=113#0000000057F800A4
gyro1=112#0A00ECFF0500016E
accel1=113#0000000057F801B9
gyro2=112#0A00ECFF05000249
accel2=113#0000000057F8029E
mag0=114#C4090000EA1000B9
# DroneCAN from node 20 (the AHRS), priority 8: ahrs.RawIMU (integration_interval -1, no
# covariance: 47 bytes, seven frames) with transfer IDs 0 and 1, MagneticFieldStrength2 with ID 0.
rawimu0_0=0803EB14#B3C0000000000080
rawimu0_1=0803EB14#0000000080BF1F20
rawimu0_2=0803EB14#211FA51F1D000000
rawimu0_3=0803EB14#0000000000000020
rawimu0_4=0803EB14#0000000000000000
rawimu0_5=0803EB14#E7C8000000000020
rawimu0_6=0803EB14#0000000000000040
rawimu1_0=0803EB14#B3C0000000000081
rawimu1_1=0803EB14#0000000080BF1F21
rawimu1_2=0803EB14#211FA51F1D000001
rawimu1_3=0803EB14#0000000000000021
rawimu1_4=0803EB14#0000000000000001
rawimu1_5=0803EB14#E7C8000000000021
rawimu1_6=0803EB14#0000000000000041
mag2_0=0803EA14#0000340000EE36C0

# same_columns A B: the columns t, phi, theta, psi, p, q, r, l, m, n of two trajectory.csv files are
# equal row for row (fsmc-plant's has no FC in its process, so no estimate columns to compare).
same_columns() {
  awk -F, 'BEGIN { n = split("t phi theta psi p q r l m n", want, " ") }
    FNR == 1 { for (i = 1; i <= NF; i++) col[FILENAME, $i] = i; next }
    NR == FNR { for (j = 1; j <= n; j++) a[FNR, j] = $(col[FILENAME, want[j]]); rows = FNR; next }
    { for (j = 1; j <= n; j++) if (a[FNR, j] != $(col[FILENAME, want[j]])) { bad++; break } ; rows2 = FNR }
    END { exit !(bad == 0 && rows == rows2 && rows > 1) }' "$1" "$2"
}
# count PATTERN: candump lines matching the extended regular expression.
count() { grep -cE "$1" "$work/dump.txt"; }

# ---- (1) DroneCAN: two nodes over vcan0
fsmc-sil --config "$work/imu_dc.json" --protocol dronecan --duration "$dur" -q --out "$work/dc_inproc" || bad "in-process DroneCAN imu run"
candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --protocol dronecan --config "$work/imu_dc.json" --arm -q --idle-exit-ms 2000 --stats "$work/dc_fc.json" &
fc=$!
sleep 0.5
fsmc-plant --can vcan0 --protocol dronecan --config "$work/imu_dc.json" --duration "$dur" -q --out "$work/dc_plant" \
  || bad "fsmc-plant --protocol dronecan (sensors imu)"
wait "$fc" || bad "fsmc-fc --protocol dronecan (sensors imu) exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null
steps=$(awk -v d="$dur" 'BEGIN { printf "%d", d * 250 + 0.5 }')
mags=$(awk -v d="$dur" 'BEGIN { printf "%d", d * 100 + 0.5 }')
# candump -L: "(seconds.micros) vcan0 ID#DATA". RawIMU (1003 = 0x3EB) and MagneticFieldStrength2
# (1002 = 0x3EA) from node 20, any priority.
n=$(count ' ..03EB14#')
[ "$n" -eq $((steps * 7)) ] && ok "RawIMU: $n frames, 7 per period ($steps periods)" || bad "RawIMU frames $n (want $((steps * 7)))"
n=$(count ' ..03EA14#')
[ "$n" -eq "$mags" ] && ok "MagneticFieldStrength2: $n frames (100 Hz)" || bad "MagneticFieldStrength2 frames $n (want $mags)"
n=$(count ' ..03E814#')
[ "$n" -eq 0 ] && ok "no ahrs.Solution with sensors imu" || bad "$n ahrs.Solution frames with sensors imu"
tr -d ' \n' <"$work/dc_fc.json" | grep -q "\"samples\":$steps," && ok "the FC took $steps IMU samples" \
  || bad "FC samples: $(tr -d ' \n' <"$work/dc_fc.json" | grep -o '"samples":[0-9]*')"
tr -d ' \n' <"$work/dc_plant/summary.json" | grep -q "\"frames_applied\":$steps," && ok "the vehicle applied $steps commands, one a period" \
  || bad "vehicle: $(tr -d ' \n' <"$work/dc_plant/summary.json" | grep -o '"frames_applied":[0-9]*')"
# The FC's NodeStatus (341 = 0x155 from node 10, priority 16): byte 4 is health (bits 7-6), mode
# (5-3), sub-mode (2-0); the last one before it exits: OPERATIONAL (0), health OK (0), aligned.
last=$(grep ' 1001550A#' "$work/dump.txt" | tail -n 1 | sed 's/.*#//')
b4=$(echo "$last" | cut -c9-10)
if [ -n "$b4" ] && [ $((0x$b4 & 0xF8)) -eq 0 ]; then ok "the FC's last NodeStatus: OPERATIONAL, health OK ($last)"; else
  bad "the FC's last NodeStatus: '$last' (byte 4 '$b4': want mode OPERATIONAL, health OK)"; fi
if same_columns "$work/dc_inproc/trajectory.csv" "$work/dc_plant/trajectory.csv"; then
  ok "two DroneCAN nodes on raw samples over vcan0: attitude, rates and moments row for row the in-process run's"
else
  bad "the two-process DroneCAN imu trajectory differs from the in-process one"
fi

# ---- (2) The fsmc protocol: IMU_GYRO + IMU_ACCEL each tick, MAG at 100 Hz, MOMENT_CMD back
fsmc-sil --config "$work/imu.json" --transport can --duration "$dur" -q --out "$work/fs_inproc" || bad "in-process fsmc imu run"
candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --config "$work/imu.json" --arm -q --idle-exit-ms 2000 --stats "$work/fs_fc.json" &
fc=$!
sleep 0.5
fsmc-plant --can vcan0 --config "$work/imu.json" --duration "$dur" -q --out "$work/fs_plant" || bad "fsmc-plant (sensors imu)"
wait "$fc" || bad "fsmc-fc (sensors imu) exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null
steps=$(awk -v d="$dur" 'BEGIN { printf "%d", d * 1000 + 0.5 }')
g=$(count ' 112#'); a=$(count ' 113#'); m=$(count ' 114#'); c=$(count ' 100#'); s=$(count ' 11[01]#')
[ "$g" -eq "$steps" ] && [ "$a" -eq "$steps" ] && ok "IMU_GYRO and IMU_ACCEL: $g and $a frames, one each a tick" \
  || bad "IMU_GYRO $g, IMU_ACCEL $a frames (want $steps each)"
[ "$m" -eq "$mags" ] && ok "MAG: $m frames (100 Hz)" || bad "MAG frames $m (want $mags)"
[ "$s" -eq 0 ] && ok "no ATTITUDE or RATES with sensors imu" || bad "$s ATTITUDE/RATES frames with sensors imu"
[ "$c" -eq "$steps" ] && ok "the FC's MOMENT_CMD: $c, one per IMU pair" || bad "MOMENT_CMD frames $c (want $steps)"
tr -d ' \n' <"$work/fs_plant/summary.json" | grep -q "\"frames_applied\":$steps," && ok "the vehicle applied $steps commands" \
  || bad "vehicle: $(tr -d ' \n' <"$work/fs_plant/summary.json" | grep -o '"frames_applied":[0-9]*')"
if same_columns "$work/fs_inproc/trajectory.csv" "$work/fs_plant/trajectory.csv"; then
  ok "fsmc-fc and fsmc-plant on raw samples over vcan0: attitude, rates and moments row for row the in-process run's"
else
  bad "the two-process fsmc imu trajectory differs from the in-process one"
fi
# The last MOMENT_CMD is the law's, not the fail-safe's zeros: the FC flew its estimate.
lastcmd=$(grep ' 100#' "$work/dump.txt" | tail -n 1 | sed 's/.*#//')
case "$lastcmd" in 000000000000*|"") bad "the last MOMENT_CMD is zero ($lastcmd)" ;; *) ok "the last MOMENT_CMD commands moments ($lastcmd)" ;; esac

# ---- (3) cansend feeds an FC with no vehicle: one tick per IMU sample, zero moments while aligning
candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --config "$work/imu.json" --arm -q --idle-exit-ms 1500 --stats "$work/cs_fc.json" &
fc=$!
sleep 0.5
for f in "$mag0" "$gyro0" "$accel0" "$gyro1" "$accel1" "$gyro2" "$accel2"; do cansend vcan0 "$f"; done
wait "$fc" || bad "fsmc-fc (cansend) exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null
tr -d ' \n' <"$work/cs_fc.json" | grep -qE '"ticks":3[,}]' && tr -d ' \n' <"$work/cs_fc.json" | grep -qE '"samples":3[,}]' \
  && ok "cansend's three IMU pairs: three ticks, three samples" \
  || bad "FC after cansend: $(tr -d ' \n' <"$work/cs_fc.json" | grep -oE '"(ticks|samples)":[0-9]*' | tr '\n' ' ')"
n=$(grep ' 100#' "$work/dump.txt" | grep -c '#000000000000')
[ "$n" -eq 3 ] && ok "three MOMENT_CMD, each zero moments (the estimator still aligning: the fail-safe)" \
  || bad "MOMENT_CMD after cansend: $(grep ' 100#' "$work/dump.txt" | sed 's/.*#//' | tr '\n' ' ')"

candump -L vcan0 >"$work/dump.txt" &
dump=$!
sleep 0.2
fsmc-fc --can vcan0 --protocol dronecan --config "$work/imu_dc.json" --arm -q --idle-exit-ms 1500 --stats "$work/cd_fc.json" &
fc=$!
sleep 0.5
for f in "$mag2_0" "$rawimu0_0" "$rawimu0_1" "$rawimu0_2" "$rawimu0_3" "$rawimu0_4" "$rawimu0_5" "$rawimu0_6" \
         "$rawimu1_0" "$rawimu1_1" "$rawimu1_2" "$rawimu1_3" "$rawimu1_4" "$rawimu1_5" "$rawimu1_6"; do
  cansend vcan0 "$f"
done
wait "$fc" || bad "fsmc-fc --protocol dronecan (cansend) exit status"
sleep 0.1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null
tr -d ' \n' <"$work/cd_fc.json" | grep -q '"samples":2,' && ok "cansend's two RawIMU transfers: two samples" \
  || bad "DroneCAN FC after cansend: $(tr -d ' \n' <"$work/cd_fc.json" | grep -oE '"(ticks|samples)":[0-9]*' | tr '\n' ' ')"
tr -d ' \n' <"$work/cd_fc.json" | grep -q '"crc_mismatch":0' && ok "no transfer CRC errors" || bad "transfer CRC errors at the FC"
# actuator.ArrayCommand (1010 = 0x3F2) from node 10 after the first RawIMU frame: the FC's command.
t0=$(grep ' 0803EB14#' "$work/dump.txt" | head -n 1 | awk -F'[()]' '{ print $2 }')
n=$(grep -E ' ..03F20A#' "$work/dump.txt" | awk -F'[()]' -v t="${t0:-1e99}" '$2 > t' | wc -l)
[ "$n" -ge 2 ] && ok "the FC's ArrayCommand after the RawIMU ($n frames)" || bad "no ArrayCommand after cansend's RawIMU ($n frames)"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
