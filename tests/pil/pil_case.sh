#!/usr/bin/env bash
# Processor-in-the-loop in QEMU (netduinoplus2 = STM32F405): the firmware images fly the paper's
# scenario without noise against the simulated vehicle, frames over USART1 as SLCAN.
#   pil_case.sh q16 BIN_DIR FW_DIR SRC     the Q16 image's command stream has the recorded SHA-256
#   pil_case.sh float BIN_DIR FW_DIR SRC   the float image's moments equal the host float run's
#                                          within 1e-4 of each axis' peak
#   pil_case.sh instructions BIN FW SRC    instructions per tick under -icount, the images (the -imu Q16 one too)
#   pil_case.sh dronecan_q16 BIN FW SRC    the DroneCAN Q16 image's (fsmc-fw-dronecan-q16) command
#                                          stream over 2 s without noise has the recorded SHA-256
#   pil_case.sh q16_imu BIN FW SRC         the images on raw samples (-imu: the FC's estimator, the
#   pil_case.sh dronecan_q16_imu BIN FW SRC  vehicle's IMU and magnetometer models): the Q16 ones'
#   pil_case.sh float_imu BIN FW SRC       command streams over 2 s have the recorded SHA-256 (the
#                                          host's, test_board_bxcan checks the same files), the
#                                          float one's moments are the host float run's
#   pil_case.sh mavlink BIN FW SRC         the Q16 image's MAVLink line (USART2, fsmc-pil --mavlink) to
#                                          the test ground station (tests/mavlink/gcs_client.py):
#                                          HEARTBEAT at its rate, the hash unchanged while it listens,
#                                          the parameter list complete, a PARAM_SET answered and flown
#                                          (tests/pil/mavlink_case.py)
#   FW_DIR is a board tree's bin/ (build/<preset>/bin): its CMakeCache.txt names the board, its core
#   and the images it builds (FSMC_BOARD, FSMC_CPU, FSMC_FW_VARIANTS, from the preset); each image
#   names its QEMU machine, whose SysTick clock (netduinoplus2 168 MHz, netduino2 120 MHz) turns
#   counts into instructions
# Prints "N passed, M failed".
set -u
# --reply-timeout-ms 60000 everywhere: QEMU starved of CPU (a loaded CI machine, -icount) answers a
# step in far more than the default 5 s; a firmware that really stops still fails the run.
what="$1"; bin="$2"; fw="$3"; src="$4"
tree=$(dirname "$fw"); preset=$(basename "$tree")
cached() { sed -n "s/^$1:[A-Z]*=//p" "$tree/CMakeCache.txt" | head -n 1; }
[ -f "$tree/CMakeCache.txt" ] || { echo "pil: error: no board tree $tree (build it: cmake --preset $preset && cmake --build --preset $preset)"; exit 1; }
board=$(cached FSMC_BOARD); cpu=$(cached FSMC_CPU); cpu=${cpu:-cortex-m4}; images=$(cached FSMC_FW_VARIANTS | tr ';' ' ')
[ -n "$board" ] && [ -n "$images" ] || { echo "pil: error: $tree is not a board tree (no FSMC_BOARD, FSMC_FW_VARIANTS)"; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
for img in $images; do
  [ -f "$fw/fsmc-fw-$img.elf" ] || { echo "pil: error: no $fw/fsmc-fw-$img.elf (build it: cmake --preset $preset && cmake --build --preset $preset)"; exit 1; }
done
machine=$(grep -aoE 'FSMC-QEMU-MACHINE=[a-z0-9_-]+' "$fw/fsmc-fw-q16.elf" | head -n 1 | cut -d= -f2)
case "$machine" in
  netduinoplus2) sysclk_mhz=168 ;;
  netduino2) sysclk_mhz=120 ;;
  *) echo "pil: error: $fw/fsmc-fw-q16.elf names the QEMU machine '$machine' (netduinoplus2 or netduino2)"; exit 2 ;;
esac
field() { sed -n "s/.*\"$2\": \"*\([^\",]*\)\"*,*$/\1/p" "$1" | head -n 1; }

case "$what" in
  dronecan_q16)
    # The Q16 node converts the float16 quaternion to Euler angles with integers only
    # (math::eulerFromQuaternionFixed), so the image's command stream is the host's bit for bit:
    # the recorded hash (test_dronecan_sil checks the host run against the same file).
    [ -f "$fw/fsmc-fw-dronecan-q16.elf" ] || { echo "pil: error: no $fw/fsmc-fw-dronecan-q16.elf (build it: cmake --build --preset $preset)"; exit 1; }
    "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-dronecan-q16.elf" --protocol dronecan --no-noise --duration 2 --out "$tmp/pil" || bad "fsmc-pil dronecan q16"
    got=$(field "$tmp/pil/summary.json" command_stream_sha256)
    want=$(cat "$src/tests/golden/dronecan_q16_nonoise_2s.sha256")
    if [ "$got" = "$want" ]; then ok "$board DroneCAN Q16 command stream = the host's recorded hash $want"; else bad "DroneCAN Q16 hash $got != $want"; fi
    ;;
  q16_imu|dronecan_q16_imu)
    # On raw samples: the vehicle's sensor models (seeded, their errors on; --no-noise is the
    # disturbance only) send IMU_GYRO + IMU_ACCEL + MAG or ahrs.RawIMU + MagneticFieldStrength2, the
    # image's Q16 estimator makes the attitude. The estimator and the law are integer code, so the
    # command stream is the host's bit for bit over the 2 s (alignment, convergence and flight).
    # DroneCAN's -imu images fly at 250 Hz, one RawIMU a tick (the bus's 60 % rule; dt 0.004).
    case "$what" in
      q16_imu) image=q16-imu; proto=fsmc; dt=0.001; golden=q16_imu_nonoise_can_2s.sha256 ;;
      *) image=dronecan-q16-imu; proto=dronecan; dt=0.004; golden=dronecan_q16_imu_nonoise_2s.sha256 ;;
    esac
    "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-$image.elf" --protocol "$proto" --sensors imu --dt "$dt" \
      --no-noise --duration 2 --out "$tmp/pil" || bad "fsmc-pil $image"
    got=$(field "$tmp/pil/summary.json" command_stream_sha256)
    want=$(cat "$src/tests/golden/$golden")
    if [ "$got" = "$want" ]; then ok "$board $image command stream = the host's recorded hash $want"; else bad "$image hash $got != $want"; fi
    # The image said what it flies on, and flew: every step's command applied.
    if /usr/bin/python3 - "$tmp/pil/summary.json" <<'PY'
import json, sys
pil = json.load(open(sys.argv[1]))["pil"]
r = pil["runner"]
words = (r.get("ready") or {}).get("words", [])
v = r["vehicle"]
print(f"  FSMC-READY words {words}, image sensors {r.get('sensors')}, commands applied {v['commands_applied']}, "
      f"steps without one {v['steps_without_command']}; FSMC-STATS est_aligned {pil.get('est_aligned')} est_faults {pil.get('est_faults')}")
sys.exit(0 if "imu" in words and r.get("sensors") == "imu" and v["commands_applied"] > 0 and v["steps_without_command"] == 0
         and pil.get("est_aligned") == 1 and pil.get("est_faults") == 0 else 1)
PY
    then ok "$image: FSMC-READY says imu, a command every step, the estimator aligned without a fault at the end"
    else bad "$image: FSMC-READY / commands / estimator (see above)"; fi
    # The state image refuses the imu configuration before QEMU starts: one line naming both.
    "$bin/fsmc-pil" --image "$fw/fsmc-fw-${image%-imu}.elf" --protocol "$proto" --sensors imu --dt "$dt" --out "$tmp/refused" \
      2>"$tmp/refused.err" >/dev/null
    rc=$?
    if [ "$rc" = 1 ] && [ "$(wc -l <"$tmp/refused.err")" = 1 ] && grep -q 'flies on sensors "state" but the configuration.s sensors is "imu"' "$tmp/refused.err"; then
      ok "fsmc-fw-${image%-imu} refused for sensors imu: $(cat "$tmp/refused.err")"
    else
      bad "fsmc-fw-${image%-imu} with sensors imu: rc $rc, $(head -c 300 "$tmp/refused.err")"
    fi
    ;;
  float_imu)
    # The float estimator on the FPU (or soft-float) against the host's float run on the same samples.
    "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-float-imu.elf" --sensors imu --no-noise --duration 2 \
      --out "$tmp/pil" || bad "fsmc-pil float-imu"
    "$bin/fsmc-sil" -q --sensors imu --no-noise --duration 2 --transport can --out "$tmp/host" || bad "host float imu run"
    if /usr/bin/python3 - "$tmp/pil/trajectory.csv" "$tmp/host/trajectory.csv" <<'PY'
import csv, sys
a = list(csv.DictReader(open(sys.argv[1]))); b = list(csv.DictReader(open(sys.argv[2])))
assert len(a) == len(b) == 2000, (len(a), len(b))
# The estimator's float arithmetic on the board (FPU or soft-float, its own contractions) against
# the host's: a tick's moment may round to the neighbouring MOMENT_CMD step (1e-4 N m), no more
# (the peaks of the first 2 s are 0.05 to 0.14 N m, so one step is up to 2e-3 of them).
worst = 0.0
for c in ("l", "m", "n"):
    peak = max(abs(float(r[c])) for r in b)
    diffs = [abs(float(x[c]) - float(y[c])) for x, y in zip(a, b)]
    d = max(diffs)
    worst = max(worst, d)
    print(f"  {c}: max |pil - host| = {d:.3g} N m ({d / peak:.3g} of the peak {peak:.4g}), {sum(v > 0 for v in diffs)} ticks differ")
sys.exit(0 if worst <= 1.5e-4 else 1)
PY
    then ok "$board float-imu image's moments within one MOMENT_CMD step (1e-4 N m) of the host float run's"
    else bad "float-imu moments differ from the host float run's by more than one MOMENT_CMD step"; fi
    ;;
  q16)
    "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-q16.elf" --no-noise --out "$tmp/pil" || bad "fsmc-pil q16"
    got=$(field "$tmp/pil/summary.json" command_stream_sha256)
    want=$(cat "$src/tests/golden/q16_paper_nonoise_can.sha256")
    if [ "$got" = "$want" ]; then ok "$board Q16 command stream = the host's recorded hash $want"; else bad "hash $got != $want"; fi
    ;;
  float)
    "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-float.elf" --no-noise --out "$tmp/pil" 2>"$tmp/pil.err" || bad "fsmc-pil float"
    if grep -q "steps/s" "$tmp/pil.err"; then bad "progress in a file (stderr is not a terminal)"; else ok "no progress line when stderr is a file"; fi
    # On a terminal (script(1) gives it one) the run shows its progress, the last state ending the line.
    script -qec "'$bin/fsmc-pil' --reply-timeout-ms 60000 --image '$fw/fsmc-fw-float.elf' --no-noise --duration 0.3 --out '$tmp/tty' -q" \
      /dev/null >"$tmp/tty.log" </dev/null || bad "fsmc-pil on a terminal"
    if grep -q "fsmc-pil: 300/300 steps, .* steps/s, done in" "$tmp/tty.log"; then ok "progress on a terminal"; else bad "no progress on a terminal: $(head -c 300 "$tmp/tty.log")"; fi
    "$bin/fsmc-sil" -q --no-noise --transport can --out "$tmp/host" || bad "host float run"
    if /usr/bin/python3 - "$tmp/pil/trajectory.csv" "$tmp/host/trajectory.csv" <<'PY'
import csv, sys
a = list(csv.DictReader(open(sys.argv[1]))); b = list(csv.DictReader(open(sys.argv[2])))
assert len(a) == len(b) == 10000, (len(a), len(b))
worst = 0.0
for c in ("l", "m", "n"):
    peak = max(abs(float(r[c])) for r in b)
    d = max(abs(float(x[c]) - float(y[c])) for x, y in zip(a, b))
    worst = max(worst, d / peak)
    print(f"  {c}: max |pil - host| = {d:.3g} N m, {d / peak:.3g} of the peak {peak:.4g}")
sys.exit(0 if worst <= 1e-4 else 1)
PY
    then ok "$board float image's moments within 1e-4 of the host float run's peak"; else bad "float moments differ by more than 1e-4 of the peak"; fi
    ;;
  instructions)
    # -icount shift=3: 8 ns of virtual time per instruction; QEMU's SysTick runs at the machine's
    # clock (netduinoplus2 168 MHz: 1.344 counts per instruction; netduino2 120 MHz: 0.96).
    per=$(awk -v m="$sysclk_mhz" 'BEGIN { printf "%.3f", m * 0.008 }')
    count() { grep -oE "(^| )$1=[0-9]+" "$2" | head -n 1 | cut -d= -f2; }  # the whole key, not a suffix
    show() {  # show IMAGE FILE KEY...: each SysTick figure and its instructions
      local img="$1" file="$2"; shift 2
      for k in "$@"; do
        v=$(count "$k" "$file")
        [ -n "$v" ] || { bad "no $k for $img"; continue; }
        awk -v n="$img" -v k="$k" -v v="$v" -v p="$per" 'BEGIN { printf "  %s %s: %d SysTick counts = %.0f instructions\n", n, k, v, v / p }'
      done
    }
    for img in float q16; do
      "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-$img.elf" --no-noise --duration 1 --icount 3 --out "$tmp/$img" >"$tmp/$img.txt" || bad "fsmc-pil --icount $img"
      show "$img" "$tmp/$img.txt" law_cycles_mean tick_cycles_mean tick_cycles_max
      law=$(count law_cycles_mean "$tmp/$img.txt")
      if [ "$img" = float ] && [ "$cpu" = cortex-m4 ] && [ -n "$law" ]; then  # the FPU core
        awk -v v="$law" -v p="$per" 'BEGIN { exit !(v / p < 2000) }' && ok "float law under 2,000 instructions per tick" || bad "float law over 2,000 instructions"
      fi
      if [ "$img" = q16 ] && [ "$cpu" = cortex-m3 ] && [ -n "$law" ]; then
        # The Q16 law is integer Thumb-2 code that both cores run alike: the M3's count must be the
        # M4's (which also checks the two SysTick clocks this case assumes).
        m4="$src/build/stm32f4/bin/fsmc-fw-q16.elf"
        if [ -f "$m4" ] && "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$m4" --no-noise --duration 0.2 --icount 3 --out "$tmp/m4" >"$tmp/m4.txt"; then
          l4=$(count law_cycles_mean "$tmp/m4.txt")
          awk -v a="$law" -v b="$l4" 'BEGIN { ia = a / 0.96; ib = b / 1.344; printf "  Q16 law: Cortex-M3 %.0f, Cortex-M4 %.0f instructions\n", ia, ib; d = ia - ib; exit !(d < 0.01 * ib && -d < 0.01 * ib) }' \
            && ok "Q16 law: the same instruction count on the M3 and the M4" || bad "Q16 law instruction counts differ between the M3 and the M4"
        else
          bad "no M4 Q16 run to compare with ($m4)"
        fi
      fi
    done
    # The DroneCAN images: the flight's tick, and the node probe (firmware/board/main.cpp): the
    # receive of one ahrs.Solution (reassembly, decode, quaternion to Euler) or, in the -imu image,
    # one ahrs.RawIMU (seven frames, the estimator's update) and every fifth tick one
    # MagneticFieldStrength2; the tick with motors (law, mixer, esc.RawCommand, ArrayCommand at
    # 100 Hz), the mixer alone. The -imu image flies at 250 Hz (dt 0.004, the bus's 60 % rule).
    for img in dronecan-float dronecan-q16 dronecan-q16-imu; do
      case " $images " in *" $img "*) ;; *) continue ;; esac  # the board's build has no DroneCAN images
      extra=""; keys=""
      case "$img" in *-imu) extra="--sensors imu --dt 0.004"; keys="estimator_cycles_mean estimator_mag_cycles_mean" ;; esac
      # shellcheck disable=SC2086  # $extra: two options or none
      "$bin/fsmc-pil" --reply-timeout-ms 60000 --image "$fw/fsmc-fw-$img.elf" --protocol dronecan $extra --no-noise --duration 1 --icount 3 --out "$tmp/$img" >"$tmp/$img.txt" || bad "fsmc-pil --icount $img"
      # shellcheck disable=SC2086
      show "$img" "$tmp/$img.txt" law_cycles_mean tick_cycles_mean tick_cycles_max probe_rx_cycles_mean probe_tick_cycles_mean probe_tick_cycles_max mixer_cycles_mean $keys
      rx=$(count probe_rx_cycles_mean "$tmp/$img.txt"); tk=$(count probe_tick_cycles_mean "$tmp/$img.txt")
      [ -n "$rx" ] && [ -n "$tk" ] && awk -v n="$img" -v a="$rx" -v b="$tk" -v p="$per" 'BEGIN { printf "  %s per tick with the transport and the mixer (probe rx + tick): %.0f instructions\n", n, (a + b) / p }'
      # Issue 24's budget: the DroneCAN Q16 tick on raw samples at most 12,000 instructions on the M3.
      if [ "$img" = dronecan-q16-imu ] && [ "$cpu" = cortex-m3 ] && [ -n "$rx" ] && [ -n "$tk" ]; then
        awk -v a="$rx" -v b="$tk" -v p="$per" 'BEGIN { exit !((a + b) / p <= 12000) }' \
          && ok "$img: probe rx + tick within the M3 budget of 12,000 instructions" \
          || bad "$img: probe rx + tick over the M3 budget of 12,000 instructions"
      fi
      if [ "$img" = dronecan-q16-imu ]; then
        # 600 RawIMU taken as samples (the estimator aligned in the 100 uncounted ticks), and at
        # least every RawCommand and ArrayCommand sent (the node reports more while the ESCs stay
        # silent and the estimator's state changes).
        sent=$(count probe_frames_sent "$tmp/$img.txt")
        if [ "$(count probe_samples "$tmp/$img.txt")" = 600 ] && [ -n "$sent" ] && [ "$sent" -ge 840 ]; then
          ok "$img node probe: 600 RawIMU samples in, $sent frames out (600 RawCommand, 120 x 2 ArrayCommand and the node's reports)"
        else
          bad "$img node probe: samples $(count probe_samples "$tmp/$img.txt"), frames ${sent:-none} (want 600, at least 840)"
        fi
        continue
      fi
      # 600 samples taken; 600 RawCommands (1 frame) + 120 ArrayCommands (2 frames) + 1 NodeStatus.
      if [ "$(count probe_samples "$tmp/$img.txt")" = 600 ] && [ "$(count probe_frames_sent "$tmp/$img.txt")" = 852 ]; then
        ok "$img node probe: 600 samples in, 852 frames out (600 RawCommand, 120 x 2 ArrayCommand, NodeStatus, 3 SafetyState, 3 ArmingStatus, the 5-frame LogMessage of the ESCs that never report)"
      else
        bad "$img node probe: samples $(count probe_samples "$tmp/$img.txt"), frames $(count probe_frames_sent "$tmp/$img.txt") (want 600, 852)"
      fi
    done
    ;;
  mavlink)
    # Two flights of the fsmc Q16 image with USART2 on UDP: one ground station listening (10 s),
    # one listing the parameters and setting LAMBDA_X (3 s); the checks are the script's lines.
    [ -f "$src/tests/mavlink/gcs_client.py" ] || { echo "pil: error: no $src/tests/mavlink/gcs_client.py"; exit 2; }
    if /usr/bin/python3 "$src/tests/pil/mavlink_case.py" "$bin" "$fw" "$src" "$tmp"; then
      ok "$board Q16 image's MAVLink telemetry line: heartbeat, hash, parameters, PARAM_SET"
    else
      bad "$board Q16 image's MAVLink telemetry line (see above)"
    fi
    ;;
  *) echo "pil: error: unknown case $what"; exit 2 ;;
esac
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
