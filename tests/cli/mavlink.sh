#!/usr/bin/env bash
# fsmc-sil and fsmc-fc with a MAVLink ground station (--mavlink udp:HOST:PORT), against an
# independent one: tests/mavlink/gcs_client.py (Python's standard library; the layouts and
# CRC_EXTRA computed from mavlink/'s XML), listening on 127.0.0.1 as QGroundControl does on 14550.
#
#   - bad addresses, ports and options: one error line each, exit 2 (the parser) or 1 (a host that
#     does not resolve, transport hal which has no FC node), no output folder left behind;
#   - a 10 s flight at --speed 20: the streams at their default rates (HEARTBEAT 1 Hz, SYS_STATUS
#     1 Hz, ATTITUDE 15 Hz, ATTITUDE_QUATERNION 10 Hz, ATTITUDE_TARGET 2 Hz; no SERVO_OUTPUT_RAW
#     with actuators moments), every frame's checksum good, no sequence gap, the parameter list
#     complete (PARAM_VALUE's count = the node's: the live table less the PID's, which the FSMC
#     does not serve), ATTITUDE equal to the trajectory's attitude at its time_boot_ms, a
#     REQUEST_MESSAGE answered, the bytes summary.json counts = the bytes the client got, the run
#     paced (no faster than 20x);
#   - PARAM_SET LAMBDA_X 5 -> 10 at t = 5 s: the trajectory equals a run without it up to the write
#     and differs from the write's time on (the roll moment), the echo says 10;
#   - a ground station nobody listens for (a closed port): trajectory.csv and the command stream's
#     SHA-256 equal to a run without --mavlink, the refusals counted;
#   - fsmc-fc --mavlink: the same client sees its HEARTBEAT and its parameter list.
#
#   tests/cli/mavlink.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
root=$(cd "$2" && pwd)
bin=$CLI_BIN
client="$root/tests/mavlink/gcs_client.py"
defs="$root/mavlink"
py=/usr/bin/python3
[ -x "$py" ] || py=python3

# A UDP port on 127.0.0.1 nobody listens on (bound by a process that has exited).
closed_port() { "$py" -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
here=127.0.0.1:$(closed_port)

# ---- bad input: one line each
for tool in fsmc-sil fsmc-fc; do
  if [ $tool = fsmc-sil ]; then base=(--out "$tmp/never"); else base=(--slcan "$tmp/no-such-line"); fi
  expect_error --status 2 --absent "$tmp/never" $tool "tcp scheme"     "scheme 'tcp' is not udp"          "${base[@]}" --mavlink tcp:127.0.0.1:5760
  expect_error --status 2 --absent "$tmp/never" $tool "no scheme"      "is not udp:HOST:PORT: no scheme"  "${base[@]}" --mavlink 127.0.0.1
  expect_error --status 2 --absent "$tmp/never" $tool "no port"        "no port"                          "${base[@]}" --mavlink udp:127.0.0.1
  expect_error --status 2 --absent "$tmp/never" $tool "empty port"     "no port"                          "${base[@]}" --mavlink udp:127.0.0.1:
  expect_error --status 2 --absent "$tmp/never" $tool "no host"        "no host"                          "${base[@]}" --mavlink udp::14550
  expect_error --status 2 --absent "$tmp/never" $tool "port 0"         "port 0 is outside 1..65535"       "${base[@]}" --mavlink udp:127.0.0.1:0
  expect_error --status 2 --absent "$tmp/never" $tool "port 65536"     "port 65536 is outside 1..65535"   "${base[@]}" --mavlink udp:127.0.0.1:65536
  expect_error --status 2 --absent "$tmp/never" $tool "huge port"      "is outside 1..65535"              "${base[@]}" --mavlink udp:127.0.0.1:99999999999999999999
  expect_error --status 2 --absent "$tmp/never" $tool "port not a number" "port 'qgc' is not a number"    "${base[@]}" --mavlink udp:127.0.0.1:qgc
  expect_error --status 2 --absent "$tmp/never" $tool "negative port"  "port '-1' is not a number"        "${base[@]}" --mavlink udp:127.0.0.1:-1
  expect_error --status 2 --absent "$tmp/never" $tool "bad dotted quad" "host '300.1.1.1' is neither"     "${base[@]}" --mavlink udp:300.1.1.1:14550
  expect_error --status 2 --absent "$tmp/never" $tool "three numbers"  "host '127.0.1' is neither"        "${base[@]}" --mavlink udp:127.0.1:14550
  expect_error --status 2 --absent "$tmp/never" $tool "bad host name"  "host 'ground_station' is neither" "${base[@]}" --mavlink udp:ground_station:14550
  expect_error --status 2 --absent "$tmp/never" $tool "IPv6"           "IPv4 only"                        "${base[@]}" --mavlink "udp:[::1]:14550"
  expect_error --status 2 --absent "$tmp/never" $tool "sysid 0"        "--mavlink-sysid: 0 is outside [1, 255]" "${base[@]}" --mavlink udp:$here --mavlink-sysid 0
  expect_error --status 2 --absent "$tmp/never" $tool "sysid 256"      "--mavlink-sysid: 256 is outside [1, 255]" "${base[@]}" --mavlink udp:$here --mavlink-sysid 256
  expect_error --status 2 --absent "$tmp/never" $tool "sysid without --mavlink" "--mavlink-sysid requires --mavlink" "${base[@]}" --mavlink-sysid 7
  expect_error --status 2 --absent "$tmp/never" $tool "local port 0"   "--mavlink-local-port: 0 is outside [1, 65535]" "${base[@]}" --mavlink udp:$here --mavlink-local-port 0
  # The environment's refusals: exit 1.
  expect_error --status 1 --absent "$tmp/never" $tool "host that does not resolve" \
    "--mavlink udp:no-such-host.invalid:14550: cannot resolve UDP host 'no-such-host.invalid'" "${base[@]}" --mavlink udp:no-such-host.invalid:14550
done
expect_error --status 1 --absent "$tmp/never" fsmc-sil "transport hal" 'a MAVLink ground station needs transport "can"' \
  --out "$tmp/never" --transport hal --mavlink udp:$here
printf '{"transport": "hal"}\n' >"$tmp/hal.json"
expect_error --status 1 --absent "$tmp/never" fsmc-sil "transport hal from --config" 'needs transport "can"' \
  --out "$tmp/never" --config "$tmp/hal.json" --mavlink udp:$here
expect_error --status 2 --absent "$tmp/never" fsmc-sil "speed 0"    "--speed: 0 is outside" --out "$tmp/never" --speed 0
expect_error --status 2 --absent "$tmp/never" fsmc-sil "speed fast" "'fast' is not a number" --out "$tmp/never" --speed fast

# ---- a ground station watches and tunes a flight
start_client() {  # start_client NAME ARGS...: the client in the background; its port in $port
  local name=$1; shift
  "$py" "$client" --definitions "$defs" --loopback --port-file "$tmp/$name.port" "$@" >"$tmp/$name.json" 2>"$tmp/$name.err" &
  client_pid=$!
  for _ in $(seq 200); do [ -s "$tmp/$name.port" ] && break; sleep 0.02; done
  port=$(cat "$tmp/$name.port" 2>/dev/null || echo 0)
}
"$bin/fsmc-sil" --print-params >"$tmp/params.md" || fail "fsmc-sil --print-params"
flight=(--transport can --duration 10 --seed 3)
start_client watch --request-params --set LAMBDA_X=10@5000 --command 512:148 --timeout 20
CLI_TIMEOUT=20 cli_run fsmc-sil "${flight[@]}" --mavlink udp:127.0.0.1:$port --mavlink-sysid 42 --speed 20 --out "$tmp/tuned"
[ "$rc" -eq 0 ] && ok || fail "fsmc-sil --mavlink run: rc=$rc: $(head -c 500 "$tmp/err")"
cp "$tmp/out" "$tmp/tuned.txt"
wait "$client_pid" || fail "gcs_client: $(head -c 500 "$tmp/watch.err")"
cli_run fsmc-sil "${flight[@]}" --out "$tmp/plain"
[ "$rc" -eq 0 ] && ok || fail "fsmc-sil plain run: rc=$rc: $(head -c 500 "$tmp/err")"
# Nobody listening: the same flight as without.
CLI_TIMEOUT=20 cli_run fsmc-sil "${flight[@]}" --mavlink udp:$here --speed 50 --out "$tmp/unheard"
[ "$rc" -eq 0 ] && ok || fail "fsmc-sil --mavlink to a closed port: rc=$rc: $(head -c 500 "$tmp/err")"
grep -q "^fsmc-sil: mavlink: udp 127.0.0.1:[0-9]* from local port [0-9]*, system 42, transport can (the ground station talks to the FC node), paced at 20x real time" "$tmp/tuned.txt" &&
  ok || fail "the run's mavlink line: $(head -n 2 "$tmp/tuned.txt")"

"$py" - "$tmp" <<'EOF' >"$tmp/checks.txt" 2>&1 || fail "checks crashed: $(tail -n 5 "$tmp/checks.txt")"
import csv, json, math, re, sys
tmp = sys.argv[1]
out = []
def check(what, good, detail=""):
    out.append(("ok " if good else "FAIL ") + what + ("" if good else ": " + str(detail)))
c = json.load(open(tmp + "/watch.json"))
dur = 10.0
msgs = c["messages"]
for name, hz in [("HEARTBEAT", 1), ("SYS_STATUS", 1), ("ATTITUDE", 15), ("ATTITUDE_QUATERNION", 10), ("ATTITUDE_TARGET", 2)]:
    n = msgs.get(name, 0)
    check("%s count %d for %g Hz over %g s" % (name, n, hz, dur), abs(n - hz * dur) <= 1, msgs)
check("no SERVO_OUTPUT_RAW with actuators moments", "SERVO_OUTPUT_RAW" not in msgs, msgs)
check("every frame's checksum good", c["bad_crc"] == 0 and c["garbage_bytes"] == 0, (c["bad_crc"], c["garbage_bytes"]))
check("no unknown message", not c["unknown_ids"], c["unknown_ids"])
check("no sequence gap", c["lost"] == 0, c["lost"])
check("the vehicle is system 42, component 1", c["vehicle"] == {"sysid": 42, "compid": 1}, c["vehicle"])
hb = c["last"]["HEARTBEAT"]
check("HEARTBEAT: a quadrotor (type 2), MAVLink 3", hb["type"] == 2 and hb["mavlink_version"] == 3, hb)
# The node's parameters: the live table's rows, less the PID's (the FSMC serves only its own).
rows = [l for l in open(tmp + "/params.md") if re.match(r"^\| [0-9]+ \|", l)]
served = [l for l in rows if "`fsmc.pid." not in l]
check("param_count %s = the node's %d" % (c["param_count"], len(served)), c["param_count"] == len(served), len(rows))
check("every parameter listed (%d)" % len(c["params"]), len(c["params"]) == len(served) and
      sorted(p["index"] for p in c["params"].values()) == list(range(len(served))), sorted(c["params"]))
lx = c["params"].get("LAMBDA_X")
check("LAMBDA_X listed, REAL32 (9)", lx is not None and lx["type"] == 9, lx)
s = c["set"]
check("PARAM_SET echoed with the new value", s is not None and s["answer"] is not None and s["answer"]["value"] == 10.0, s)
check("COMMAND_ACK for REQUEST_MESSAGE accepted", {"command": 512, "result": 0} in c["acks"], c["acks"])
check("AUTOPILOT_VERSION sent on request", msgs.get("AUTOPILOT_VERSION", 0) == 1, msgs)
check("paced: %.2f s of wall time for 10 s at 20x" % c["wall_s"], c["wall_s"] >= 0.9 * (dur - 1) / 20, c["wall_s"])

def rows_of(path):
    with open(path) as f:
        r = list(csv.reader(f))
    return r[0], r[1:]
head, tuned = rows_of(tmp + "/tuned/trajectory.csv")
_, plain = rows_of(tmp + "/plain/trajectory.csv")
t_i, phi_i, l_i = head.index("t"), head.index("phi"), head.index("l")
# ATTITUDE is what the FC flew: the trajectory's attitude at its time (within the frames' 1e-4 rad).
att = c["last"]["ATTITUDE"]
row = min(tuned, key=lambda r: abs(float(r[t_i]) - att["time_boot_ms"] / 1000.0))
check("ATTITUDE.roll %.5f = phi %.5f at %d ms" % (att["roll"], float(row[phi_i]), att["time_boot_ms"]),
      abs(att["roll"] - float(row[phi_i])) < 2e-3)
# The write shows in the trajectory from its time on, and nothing before it.
first = next((i for i, (a, b) in enumerate(zip(tuned, plain)) if a != b), None)
check("the tuned run differs from the plain one", first is not None)
if first is not None and s is not None and s["answered_by_ms"] is not None:
    t_first = float(tuned[first][t_i])
    lo, hi = s["sent_after_ms"] / 1000.0, s["answered_by_ms"] / 1000.0 + 0.0025
    check("first difference at t = %.3f s, the write between %.3f and %.3f s" % (t_first, lo, hi), lo <= t_first <= hi)
    check("it is the roll moment that changes first", tuned[first][l_i] != plain[first][l_i], (tuned[first], plain[first]))
    dl = max(abs(float(a[l_i]) - float(b[l_i])) for a, b in zip(tuned[first:], plain[first:]))
    check("roll moments after the write differ by up to %.2e N m" % dl, dl > 1e-4)
    print("figure: PARAM_SET LAMBDA_X 5 -> 10 sent after t = %.3f s, first changed row t = %.3f s, max |dl| after %.3e N m"
          % (lo, t_first, dl))
su, sp, sn = (json.load(open(tmp + "/%s/summary.json" % d)) for d in ("tuned", "plain", "unheard"))
m = su["mavlink"]
check("summary's tx_bytes %d = the client's bytes %d" % (m["link"]["tx_bytes"], c["bytes"]), m["link"]["tx_bytes"] == c["bytes"])
check("nothing dropped on the link", m["link"]["tx_dropped"] == 0 and m["link"]["errors"] == 0, m)
print("figure: %.0f B/s sent at the defaults (%d bytes over %.1f s, the parameter list included), %d parameters"
      % (m["tx_bytes_per_s"], m["link"]["tx_bytes"], m["flight_s"], c["param_count"]))
check("the tuned run's command stream differs", su["command_stream_sha256"] != sp["command_stream_sha256"])
# A ground station nobody listens for changes nothing.
check("unheard: the command stream's SHA-256 as without --mavlink", sn["command_stream_sha256"] == sp["command_stream_sha256"])
check("unheard: trajectory.csv as without --mavlink", open(tmp + "/unheard/trajectory.csv").read() == open(tmp + "/plain/trajectory.csv").read())
check("unheard: the refusals counted (%d), telemetry still sent" % sn["mavlink"]["link"]["errors"],
      sn["mavlink"]["link"]["errors"] > 0 and sn["mavlink"]["link"]["tx_bytes"] > 0, sn["mavlink"])
print("\n".join(out))
EOF
while read -r line; do
  case "$line" in
    ok*) ok "${line#ok }" ;;
    FAIL*) fail "${line#FAIL }" ;;
    figure:*) [ -n "${CLI_VERBOSE:-}" ] && echo "$line" ;;
    *) fail "checks: $line" ;;
  esac
done <"$tmp/checks.txt"

# ---- fsmc-fc: its endpoint beside the node (no vehicle: its HEARTBEAT and the list go on without samples)
start_client fc --request-params --idle 0.6 --timeout 10
CLI_TIMEOUT=10 cli_run fsmc-fc --slcan "pty:$tmp/fc-line" --duration 1.5 --mavlink udp:127.0.0.1:$port
[ "$rc" -eq 0 ] && ok || fail "fsmc-fc --mavlink: rc=$rc: $(head -c 500 "$tmp/err")"
wait "$client_pid" || fail "gcs_client (fsmc-fc): $(head -c 500 "$tmp/fc.err")"
"$py" - "$tmp/fc.json" "$tmp/watch.json" <<'EOF' >"$tmp/fc-checks.txt" 2>&1 || fail "fsmc-fc checks crashed: $(tail -n 3 "$tmp/fc-checks.txt")"
import json, sys
c, sil = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
hb = c["messages"].get("HEARTBEAT", 0)
print(("ok" if 1 <= hb <= 3 else "FAIL") + " fsmc-fc: %d HEARTBEATs in 1.5 s" % hb)
print(("ok" if c["param_count"] == sil["param_count"] and len(c["params"]) == c["param_count"] else "FAIL") +
      " fsmc-fc: %s parameters listed, as fsmc-sil's node" % c["param_count"])
print(("ok" if c["bad_crc"] == 0 and c["lost"] == 0 else "FAIL") + " fsmc-fc: frames good")
EOF
while read -r line; do
  case "$line" in ok*) ok "${line#ok }" ;; *) fail "$line" ;; esac
done <"$tmp/fc-checks.txt"

cli_summary
