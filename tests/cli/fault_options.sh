#!/usr/bin/env bash
# fsmc-sil's --fault-* options: the same faults given on the command line and in config.json give
# the same run byte for byte; command-line faults extend/override the file's; the written
# config.json reproduces the run; bad values give one clear error line and a non-zero exit.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$(dirname "$1")"
sil="$CLI_BIN/fsmc-sil"

# sil_error CASE NEEDLE ARGS...: lib.sh's checker for fsmc-sil, which also wants no $tmp/x written.
sil_error() { expect_error --absent "$tmp/x" fsmc-sil "$@"; }

# Field $2 (dotted path) of JSON file $1.
json_get() { python3 -c "import json,sys; v=json.load(open(sys.argv[1]))
for k in sys.argv[2].split('.'): v=v[int(k)] if isinstance(v,list) else v[k]
print(json.dumps(v, sort_keys=True))" "$1" "$2"; }

# 1. Every fault in config.json ...
cat >"$tmp/faults.json" <<'JSON'
{"transport": "can",
 "faults": {"loss": {"MOMENT_CMD": 0.05}, "delay_ticks": {"RATES": 1}, "duplicate": {"ATTITUDE": 0.02},
            "corrupt": {"MOMENT_CMD": 0.01}, "sensor_blackout": [1.0, 1.1],
            "bus_off": [[2.0, 2.05], [4.0, 4.01]], "sensor_stuck": [3.0, 3.2],
            "sensor_noise": {"attitude_rad": 0.001, "rates_rad_s": 0.01, "window": [5.0, 9.0]}, "seed": 9}}
JSON
"$sil" -q --config "$tmp/faults.json" --out "$tmp/file" || fail "run from config.json"
# ... and the same on the command line.
"$sil" -q --transport can --fault-loss MOMENT_CMD=0.05 --fault-delay RATES=1 --fault-duplicate ATTITUDE=0.02 \
  --fault-corrupt MOMENT_CMD=0.01 --fault-blackout 1.0,1.1 --fault-bus-off 2.0,2.05 --fault-bus-off 4.0,4.01 \
  --fault-stuck 3.0,3.2 --fault-sensor-noise 0.001,0.01 --fault-sensor-noise-window 5,9 --fault-seed 9 \
  --out "$tmp/cli" || fail "run from the command line"
if cmp -s "$tmp/file/trajectory.csv" "$tmp/cli/trajectory.csv" && [ -s "$tmp/cli/trajectory.csv" ]; then ok; else
  fail "command-line faults and config.json faults give different trajectories"; fi
if [ "$(json_get "$tmp/file/config.json" faults)" = "$(json_get "$tmp/cli/config.json" faults)" ]; then ok; else
  fail "config.json records different faults"; fi
if cmp -s "$tmp/file/bus.log" "$tmp/cli/bus.log"; then ok; else fail "different bus.log"; fi
# The faults did act: the summary counts them (50 + 10 commands refused in bus-off, 200 stuck samples).
if [ "$(json_get "$tmp/cli/summary.json" loop.tx_errors)" = 60 ] \
   && [ "$(json_get "$tmp/cli/summary.json" faults.sensor.stuck_samples)" = 200 ] \
   && [ "$(json_get "$tmp/cli/summary.json" faults.sensor.noisy_samples)" = 4000 ] \
   && [ "$(json_get "$tmp/cli/summary.json" faults.vehicle_frames.blacked_out)" = 200 ]; then ok; else
  fail "summary.json fault counters"; cat "$tmp/cli/summary.json"; fi
# The written config.json reproduces the run.
"$sil" -q --config "$tmp/cli/config.json" --out "$tmp/again" || fail "rerun from the written config.json"
if cmp -s "$tmp/cli/trajectory.csv" "$tmp/again/trajectory.csv"; then ok; else fail "rerun differs"; fi
# Another fault seed, another run.
"$sil" -q --config "$tmp/cli/config.json" --fault-seed 10 --out "$tmp/seed10" || fail "run with --fault-seed 10"
if ! cmp -s "$tmp/cli/trajectory.csv" "$tmp/seed10/trajectory.csv"; then ok; else fail "--fault-seed had no effect"; fi

# 2. The command line extends the file's tables and bus-off list and overrides the rest.
"$sil" --print-config --config "$tmp/faults.json" --fault-loss ATTITUDE=0.01 --fault-loss MOMENT_CMD=0.1 \
  --fault-bus-off 6,6.5 --fault-stuck 7,7.1 --fault-seed 3 >"$tmp/printed.json" || fail "--print-config with faults"
if [ "$(json_get "$tmp/printed.json" faults.loss)" = '{"ATTITUDE": 0.01, "MOMENT_CMD": 0.1}' ] \
   && [ "$(json_get "$tmp/printed.json" faults.bus_off)" = '[[2.0, 2.05], [4.0, 4.01], [6.0, 6.5]]' ] \
   && [ "$(json_get "$tmp/printed.json" faults.sensor_stuck)" = '[7.0, 7.1]' ] \
   && [ "$(json_get "$tmp/printed.json" faults.delay_ticks)" = '{"RATES": 1}' ] \
   && [ "$(json_get "$tmp/printed.json" faults.seed)" = 3 ]; then ok; else
  fail "command line over config.json"; cat "$tmp/printed.json"; fi
# A clean run records no faults.
"$sil" --print-config >"$tmp/clean.json"
if [ "$(json_get "$tmp/clean.json" faults.bus_off)" = '[]' ] && [ "$(json_get "$tmp/clean.json" faults.sensor_stuck)" = null ] \
   && [ "$(json_get "$tmp/clean.json" faults.sensor_noise.attitude_rad)" = 0.0 ]; then ok; else fail "clean config"; fi

# 3. Bad values: one line, non-zero exit, nothing on stdout, nothing written.
c=(--transport can --out "$tmp/x")
sil_error    "unknown message name"       "unknown message 'MOMENT'"  "${c[@]}" --fault-loss MOMENT=0.05
sil_error    "probability above 1"        "'faults.loss.MOMENT_CMD'"  "${c[@]}" --fault-loss MOMENT_CMD=1.5
sil_error    "negative probability"       "'faults.duplicate.RATES'"  "${c[@]}" --fault-duplicate RATES=-0.1
sil_error    "corrupt probability"        "'faults.corrupt.ATTITUDE'" "${c[@]}" --fault-corrupt ATTITUDE=2
sil_error    "not NAME=P"                 "--fault-loss"              "${c[@]}" --fault-loss MOMENT_CMD
sil_error    "non-numeric probability"    "--fault-loss"              "${c[@]}" --fault-loss MOMENT_CMD=lots
sil_error    "fractional delay"           "--fault-delay"             "${c[@]}" --fault-delay MOMENT_CMD=1.5
sil_error    "delay beyond 1000 ticks"    "'faults.delay_ticks.MOMENT_CMD'" "${c[@]}" --fault-delay MOMENT_CMD=5000
sil_error    "bus-off t1 <= t0"           "'faults.bus_off[0]'"       "${c[@]}" --fault-bus-off 2.05,2.0
sil_error    "bus-off t1 == t0"           "'faults.bus_off[0]'"       "${c[@]}" --fault-bus-off 2,2
sil_error    "bus-off one number"         "--fault-bus-off"           "${c[@]}" --fault-bus-off 2
sil_error    "bus-off non-numbers"        "--fault-bus-off"           "${c[@]}" --fault-bus-off a,b
sil_error    "blackout before t = 0"      "'faults.sensor_blackout'"  "${c[@]}" --fault-blackout -1,1
sil_error    "stuck t1 <= t0"             "'faults.sensor_stuck'"     "${c[@]}" --fault-stuck 3.2,3
sil_error    "negative sensor noise"      "'faults.sensor_noise.attitude_rad'" "${c[@]}" --fault-sensor-noise -0.001,0.01
sil_error    "sensor noise not numbers"   "--fault-sensor-noise"      "${c[@]}" --fault-sensor-noise 0.001,x
sil_error    "noise window t1 <= t0"      "'faults.sensor_noise.window'" "${c[@]}" --fault-sensor-noise 0.001,0.01 --fault-sensor-noise-window 5,4
sil_error    "non-numeric fault seed"     "--fault-seed"              "${c[@]}" --fault-seed many
sil_error    "faults need transport can"  "transport"                 --out "$tmp/x" --fault-bus-off 2,2.05
printf '{"transport":"can","faults":{"bus_off":[[3, 2]]}}' >"$tmp/badwin.json"
sil_error    "bad window in config.json"  "'faults.bus_off[0]'"       --config "$tmp/badwin.json" --out "$tmp/x"
printf '{"transport":"can","faults":{"sensor_noise":{"attitude":0.1}}}' >"$tmp/badkey.json"
sil_error    "unknown sensor_noise key"   "'attitude'"                --config "$tmp/badkey.json" --out "$tmp/x"

# 5. DroneCAN's node silence: the option is the config's faults.node_silence, byte for byte.
printf '{"faults":{"node_silence":{"node":"ahrs","start":2.0,"duration":0.5}}}' >"$tmp/silence.json"
"$sil" -q --protocol dronecan --duration 3 --config "$tmp/silence.json" --out "$tmp/sfile" || fail "node silence from config.json"
"$sil" -q --protocol dronecan --duration 3 --fault-node-silence ahrs,2,2.5 --out "$tmp/scli" || fail "--fault-node-silence"
cmp -s "$tmp/sfile/trajectory.csv" "$tmp/scli/trajectory.csv" && ok "--fault-node-silence = config.json" \
  || fail "--fault-node-silence differs from config.json"
[ "$(json_get "$tmp/scli/summary.json" dronecan_nodes.0.silenced)" = "251" ] && ok "250 ahrs.Solution and a NodeStatus silenced" \
  || fail "silenced: $(json_get "$tmp/scli/summary.json" dronecan_nodes.0.silenced)"
sil_error    "node silence t1 <= t0"      "--fault-node-silence"      --protocol dronecan --out "$tmp/x" --fault-node-silence esc,2,1
sil_error    "unknown silent node"        "'faults.node_silence.node'" --protocol dronecan --out "$tmp/x" --fault-node-silence gps,1,2
sil_error    "node silence needs DroneCAN" "'faults.node_silence' needs protocol" "${c[@]}" --fault-node-silence ahrs,1,2

cli_summary
