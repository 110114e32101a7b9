#!/usr/bin/env bash
# fsmc-fc's and fsmc-plant's real-time options (--rt-priority, --lock-memory, --cpu, --tick-on,
# --deadline-margin-us, --slcan): bad values are refused by the parser, a request the kernel
# refuses is one error line naming it and why (SCHED_FIFO and mlockall as an unprivileged user:
# `setpriv` to nobody when run as root, with RLIMIT_RTPRIO and RLIMIT_MEMLOCK at 0 by `prlimit`),
# and a short run of the two nodes over a pseudo-terminal pair, the FC ticking on arrival, writes
# the timing fields into --stats. No figure is asserted: speed is tools/bench-rt's.
#
#   tests/cli/realtime_options.sh BIN_DIR
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
bin=$CLI_BIN
nope="$tmp/no-such-line"

for tool in fsmc-fc fsmc-plant; do
  out=(); [ "$tool" = fsmc-plant ] && out=(--out "$tmp/p")
  expect_error --status 2 $tool "priority 0"          "0 is outside [1, 99]"   --slcan "$nope" "${out[@]}" --rt-priority 0
  expect_error --status 2 $tool "priority 100"        "100 is outside [1, 99]" --slcan "$nope" "${out[@]}" --rt-priority 100
  expect_error --status 2 $tool "priority not a number" "'high' is not a whole number" --slcan "$nope" "${out[@]}" --rt-priority high
  expect_error --status 2 $tool "negative cpu"        "-1 is outside [0, 1023]" --slcan "$nope" "${out[@]}" --cpu -1
  expect_error --status 2 $tool "both --can and --slcan" "excludes"     --can vcan9 --slcan "$nope" "${out[@]}"
  expect_error --status 1 $tool "no bus"              "--can IF (SocketCAN) or --slcan PATH" "${out[@]}"
  expect_error --status 1 $tool "no such SLCAN line"  "does not exist"         --slcan "$nope" "${out[@]}"
  expect_error --status 1 $tool "pty link over a file" "not a symbolic link"  --slcan "pty:$tmp" "${out[@]}"
  # A CPU the parser takes but this machine does not have (the kernel refuses it).
  expect_error --status 1 $tool "cpu the kernel refuses" "--cpu 1000: sched_setaffinity refused (EINVAL): no such CPU" \
    --slcan "$nope" "${out[@]}" --cpu 1000
done
expect_error --status 2 fsmc-fc "tick-on without realtime" "--tick-on arrival needs --mode realtime" --slcan "$nope" --tick-on arrival
expect_error --status 2 fsmc-fc "bad tick-on"        "--tick-on"     --slcan "$nope" --mode realtime --tick-on sample
expect_error --status 2 fsmc-fc "margin without arrival" "--tick-on" --slcan "$nope" --mode realtime --deadline-margin-us 100
expect_error --status 2 fsmc-fc "negative margin"    "-5 is outside" --slcan "$nope" --mode realtime --tick-on arrival --deadline-margin-us -5

# Refused by the kernel: an unprivileged process with RLIMIT_RTPRIO 0 and RLIMIT_MEMLOCK 0.
unpriv=()
if command -v prlimit >/dev/null; then
  if [ "$(id -u)" -eq 0 ]; then
    if command -v setpriv >/dev/null && setpriv --reuid=65534 --regid=65534 --clear-groups test -x "$bin/fsmc-fc"; then
      unpriv=(setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all)
    fi
  else
    unpriv=(env)
  fi
fi
if [ ${#unpriv[@]} -gt 0 ]; then
  wrap="$tmp/unprivileged"; mkdir -p "$wrap/out"; chmod 755 "$tmp" "$wrap"; chmod 1777 "$wrap/out"
  for tool in fsmc-fc fsmc-plant; do
    printf '#!/usr/bin/env bash\nexec %s prlimit --rtprio=0 --memlock=0 -- "%s" "$@"\n' "${unpriv[*]}" "$bin/$tool" >"$wrap/$tool"
    chmod 755 "$wrap/$tool"
  done
  CLI_BIN=$wrap
  for tool in fsmc-fc fsmc-plant; do
    out=(); [ "$tool" = fsmc-plant ] && out=(--out "$wrap/out/plant")
    expect_error --status 1 $tool "SCHED_FIFO refused" \
      "--rt-priority 50: SCHED_FIFO refused (EPERM): needs CAP_SYS_NICE or root, or RLIMIT_RTPRIO >= 50 (it is 0)" \
      --slcan "$nope" "${out[@]}" --rt-priority 50
    # AddressSanitizer intercepts mlockall and makes it a no-op that succeeds (its shadow memory
    # could not be locked), so the sanitizer pass (ASAN_OPTIONS set by its test preset) cannot
    # see the kernel refuse it.
    if [ -z "${ASAN_OPTIONS:-}" ]; then
      expect_error --status 1 $tool "mlockall refused" "--lock-memory: mlockall refused (EPERM): needs CAP_IPC_LOCK" \
        --slcan "$nope" "${out[@]}" --lock-memory
    fi
  done
  [ -n "${ASAN_OPTIONS:-}" ] && echo "note: AddressSanitizer build: mlockall is a no-op there, its refusal case is skipped"
  CLI_BIN=$bin
else
  echo "note: no prlimit/setpriv here: the kernel-refusal cases are skipped"
fi

# Good input: the plant makes a pty pair, the FC ticks on each sample's arrival; both write their
# timing fields. Under SCHED_FIFO when this user may (root), else at the default scheduling.
rt=()
if [ "$(id -u)" -eq 0 ]; then rt=(--rt-priority 10 --lock-memory --cpu 0); fi
(cd "$tmp" && exec timeout -k 2 20 "$bin/fsmc-plant" --slcan "pty:$tmp/pty" --mode realtime --duration 1.5 \
   --out "$tmp/plant" --stats "$tmp/plant.json" -q "${rt[@]}") >"$tmp/plant.out" 2>"$tmp/plant.err" &
plant=$!
for _ in $(seq 100); do [ -L "$tmp/pty" ] && break; sleep 0.05; done
cli_run fsmc-fc --slcan "$tmp/pty" --mode realtime --tick-on arrival --deadline-margin-us 300 --arm --duration 0.5 \
  --stats "$tmp/fc.json" -q "${rt[@]}"
wait "$plant"; prc=$?
why=""
if [ "$rc" -ne 0 ] || [ -s "$tmp/err" ]; then why="fsmc-fc exit $rc: $(head -c 300 "$tmp/err")"
elif [ "$prc" -ne 0 ] || [ -s "$tmp/plant.err" ]; then why="fsmc-plant exit $prc: $(head -c 300 "$tmp/plant.err")"
elif [ -e "$tmp/pty" ]; then why="the pty link was left behind"
else
  why=$(python3 - "$tmp/fc.json" "$tmp/plant.json" <<'PY'
import json, sys
fc, plant = (json.load(open(p)) for p in sys.argv[1:3])
bad = []
if fc.get("tick_on") != "arrival": bad.append("tick_on")
for k in ("periods", "p50_us", "p99_us", "max_us", "deadline_misses", "deadline_margin_us"):
    if k not in fc.get("period_jitter", {}): bad.append("period_jitter." + k)
for k in ("periods", "p50_us", "p99_us", "max_us"):
    if k not in fc.get("sensor_to_command_latency", {}): bad.append("sensor_to_command_latency." + k)
if not fc.get("samples", 0) > 0: bad.append("no samples")
if not fc["sensor_to_command_latency"].get("periods", 0) > 0: bad.append("no latency samples")
if not fc.get("link", "").startswith("slcan "): bad.append("link")
for k in ("p50_us", "p99_us", "max_us", "late_commands", "steps_without_command", "commands_in_time"):
    if k not in plant.get("round_trip", {}): bad.append("round_trip." + k)
if not plant.get("round_trip", {}).get("commands_in_time", 0) > 0: bad.append("no command came back in time")
print(", ".join(bad))
PY
)
  [ -n "$why" ] && why="missing or wrong in the stats: $why"
fi
cli_result fsmc-fc "arrival run over a pty pair writes its timing" "$why"

cli_summary
