#!/usr/bin/python3
"""pil.mavlink: the fsmc Q16 image flown by fsmc-pil with its MAVLink telemetry line (USART2) on
UDP to the test ground station (tests/mavlink/gcs_client.py: an independent MAVLink 2 in Python's
standard library, the message layouts and CRC_EXTRA from the repository's mavlink/ definitions).

  mavlink_case.py BIN FW SRC OUT

 1. A ground station that only listens, over the paper's 10 s: the command stream keeps the recorded
    hash (tests/golden/q16_paper_nonoise_can.sha256: what the image flies without a ground station);
    HEARTBEAT at its 1 Hz of the flight's time, a quadrotor, armed and active; every byte the image
    queued on USART2 arrived (FSMC-STATS' mavlink_tx_bytes = the bytes received), none dropped,
    no bad checksum, no sequence gap; the bytes per second of the flight's time.
 2. One that lists the parameters and sets one, over 3 s: the list is complete (param_count = the
    image's: the FC's served table, fsmc-sil --print-params without the PID law's group), PARAM_SET LAMBDA_X = 6 (default 5) at
    1 s of flight time answered by its PARAM_VALUE with the new value, and the trajectory is run
    1's until the write takes effect, then differs.
Prints "ok: ..." / "FAIL: ..." lines and the figures; exit status 1 on any failure.
"""
import csv
import json
import os
import subprocess
import sys
import time

BIN, FW, SRC, OUT = sys.argv[1:5]
CLIENT = os.path.join(SRC, "tests", "mavlink", "gcs_client.py")
DEFS = os.path.join(SRC, "mavlink")
IMAGE = os.path.join(FW, "fsmc-fw-q16.elf")
failures = 0


def check(cond, what):
    global failures
    print(("ok: " if cond else "FAIL: ") + what)
    if not cond:
        failures += 1
    return cond


def fly(name, client_args, pil_args):
    """Start the ground station, fly the image against it, return (client JSON, summary, pil stdout)."""
    port_file = os.path.join(OUT, name + ".port")
    gcs = subprocess.Popen([sys.executable, CLIENT, "--definitions", DEFS, "--loopback", "--port-file", port_file,
                            "--idle", "1.5", "--timeout", "180"] + client_args,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 10
    while not os.path.exists(port_file):
        if gcs.poll() is not None or time.monotonic() > deadline:
            gcs.kill()
            raise SystemExit("pil.mavlink: error: the ground station did not start: " + gcs.stderr.read()[:300])
        time.sleep(0.02)
    port = int(open(port_file).read())
    out = os.path.join(OUT, name)
    pil = subprocess.run([os.path.join(BIN, "fsmc-pil"), "--reply-timeout-ms", "60000", "--image", IMAGE, "--no-noise",
                          "--mavlink", "udp:127.0.0.1:%d" % port, "--out", out] + pil_args,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        got, err = gcs.communicate(timeout=15)  # it ends 1.5 s after the image's last byte
    except subprocess.TimeoutExpired:
        gcs.kill()
        gcs.communicate()
        raise SystemExit("pil.mavlink: error: the ground station heard nothing from the image (%s)" % name)
    if pil.returncode != 0:
        raise SystemExit("pil.mavlink: error: fsmc-pil (%s) failed: %s" % (name, pil.stderr.strip()[:400]))
    if gcs.returncode != 0:
        raise SystemExit("pil.mavlink: error: the ground station failed: " + err.strip()[:400])
    summary = json.load(open(os.path.join(out, "summary.json")))
    return json.loads(got), summary, pil.stdout


def rows(path):
    return list(csv.DictReader(open(path)))


# ---- 1. listening only ------------------------------------------------------------------------
g, s, text = fly("listen", [], [])
p = s["pil"]
duration = 10.0
golden = open(os.path.join(SRC, "tests", "golden", "q16_paper_nonoise_can.sha256")).read().strip()
check(s.get("command_stream_sha256") == golden,
      "a listening ground station changes nothing: the Q16 command stream has the recorded hash %s" % golden)
check("MAVLink on USART2: udp 127.0.0.1:" in text, "fsmc-pil names QEMU's end of USART2 and the ground station's")
m = g["messages"]
hb = m.get("HEARTBEAT", 0)
check(10 <= hb <= 12, "HEARTBEAT at 1 Hz of the flight's time: %d over %.0f s (at 0 and every second to the end: 11)"
      % (hb, duration))
last = g["last"].get("HEARTBEAT", {})
check(last.get("type") == 2 and (last.get("base_mode", 0) & 128) != 0 and last.get("system_status") == 4
      and last.get("mavlink_version") == 3,
      "HEARTBEAT: a quadrotor (type 2), armed (base_mode bit 7), active (system_status 4), MAVLink 3: %s" % last)
att = m.get("ATTITUDE", 0)
check(135 <= att <= 165, "ATTITUDE at 15 Hz: %d over %.0f s" % (att, duration))
tx = p.get("mavlink_tx_bytes")
check(tx is not None and tx == g["bytes"] and p.get("mavlink_tx_dropped") == 0,
      "every byte the image queued on USART2 arrived: FSMC-STATS mavlink_tx_bytes %s = %d received, dropped %s"
      % (tx, g["bytes"], p.get("mavlink_tx_dropped")))
check(g["bad_crc"] == 0 and g["lost"] == 0 and g["garbage_bytes"] == 0 and not g["unknown_ids"],
      "no bad checksum, no sequence gap, no stray byte, no unknown message (%d frames)" % g["frames"])
print("  USART2 at the defaults: %d B in %.0f s of flight = %.0f B/s (%.1f %% of the 5,760 B/s of 57600 Bd); "
      "%d frames: %s; %.1f s wall" % (g["bytes"], duration, g["bytes"] / duration, 100 * g["bytes"] / duration / 5760,
                                       g["frames"], json.dumps(m, sort_keys=True), g["wall_s"]))

# ---- 2. the parameter protocol ------------------------------------------------------------------
table = subprocess.run([os.path.join(BIN, "fsmc-sil"), "--print-params"], stdout=subprocess.PIPE, text=True,
                       check=True).stdout
# The fsmc law's node serves the table without the PID's group (the last one, only the PID law's).
rows_ = [line.split("|") for line in table.splitlines() if line.startswith("| ") and line.split("|")[1].strip().isdigit()]
expected = sum(1 for r in rows_ if not r[2].strip().strip("`").startswith("fsmc.pid."))
g2, s2, _ = fly("params", ["--request-params", "--set", "LAMBDA_X=6@1000"], ["--duration", "3"])
n = g2.get("param_count")
check(n == expected and len({v["index"] for v in g2["params"].values()}) == expected,
      "the parameter list is complete: param_count %s, %d distinct indices, the FC's table %d"
      % (n, len({v["index"] for v in g2["params"].values()}), expected))
lx = g2["params"].get("LAMBDA_X", {})
st = g2.get("set") or {}
ans = st.get("answer") or {}
check(abs(ans.get("value", 0) - 6.0) < 1e-6 and ans.get("type") == 9,
      "PARAM_SET LAMBDA_X = 6 answered by PARAM_VALUE %s (REAL32), sent after %s ms of flight"
      % (ans, st.get("sent_after_ms")))
a = rows(os.path.join(OUT, "listen", "trajectory.csv"))
b = rows(os.path.join(OUT, "params", "trajectory.csv"))
first = next((k for k, (x, y) in enumerate(zip(a, b)) if (x["l"], x["m"], x["n"]) != (y["l"], y["m"], y["n"])), None)
sent_ms = st.get("sent_after_ms") or 0
check(first is not None and first * 1.0 >= sent_ms and len(b) == 3000,
      "the write shows in the trajectory: the moments are the listening run's for the first %s ticks, then differ "
      "(PARAM_SET sent after %s ms, its answer seen by %s ms)" % (first, sent_ms, st.get("answered_by_ms")))
sys.exit(1 if failures else 0)
