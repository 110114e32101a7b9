#!/usr/bin/env python3
"""Regenerate the seed corpus in tests/fuzz/corpus/ (committed; run_fuzzers.sh fuzzes a copy).

    python3 tests/fuzz/make_corpus.py [path/to/fsmc-sil]

The config seeds include fsmc-sil --print-config when the binary is given (else the committed
config_default.json is kept).
"""
import os
import re
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
C = os.path.join(HERE, "corpus")


def bus_params():
    """The flight controller's bus parameters in index order: docs/dronecan.md's parameter table,
    which is generated from the parameter schema (test_dronecan_sil holds it to node::kParams)."""
    with open(os.path.join(HERE, "..", "..", "docs", "dronecan.md"), encoding="utf-8") as f:
        doc = f.read()
    table = doc[doc.index("<!-- live-params"):doc.index("<!-- /live-params -->")]
    rows = re.findall(r"^\| (\d+) \| `([^`]+)` \|", table, re.M)
    assert [int(i) for i, _ in rows] == list(range(len(rows))), "docs/dronecan.md: the parameter indices"
    return [name for _, name in rows]

# ---- fuzz_can_frames: opts byte + 11-byte records (see fuzz_can_frames.cpp) -----------------
# The indices of fuzz_can_frames.cpp's kIds.
IDX = {"arm": 0, "moment": 1, "attitude": 2, "rates": 3, "setpoint": 4, "status": 5, "e2e": 6,
       "health": 7, "telem_s": 8, "telem_eta": 9, "telem_sdot": 10, "target": 11, "fc_can": 12,
       "imu_gyro": 13, "imu_accel": 14, "mag": 15, "foreign": 16}
FIX, TICK, CLOCK = 0x10, 0x20, 0x40


def rec(name, data, dlc=8, flags=FIX):
    return bytes([0x80, IDX[name], (dlc & 0x0F) | flags]) + bytes(data).ljust(8, b"\0")[:8]


def raw_id(can_id, data, dlc=8, flags=0):
    return bytes([(can_id >> 8) & 0x07, can_id & 0xFF, dlc | flags]) + bytes(data).ljust(8, b"\0")[:8]


def i16x3(vals, counter):
    return struct.pack("<hhh", *vals) + bytes([counter & 0x0F, 0])


def flight(ticks, euler=(0, 0, 0), rates=(0, 0, 0), arm=True, setpoint=(3000, 7000, 12000)):
    out = b""
    if arm:
        out += rec("arm", bytes([1, 0, 0, 0, 0, 0, 1, 0]))
    if setpoint is not None:
        out += rec("setpoint", i16x3(setpoint, 1))
    for k in range(ticks):
        out += rec("attitude", i16x3(euler, k), flags=FIX | CLOCK)
        out += rec("rates", i16x3(rates, k), flags=FIX | TICK)
    return out


def write(sub, name, data):
    d = os.path.join(C, sub)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def can_frames():
    s = "fuzz_can_frames"
    write(s, "fly_armed", b"\x00" + flight(12))
    write(s, "fly_telemetry_status", b"\x06" + flight(6, euler=(30000, 15000, -31415), rates=(-32768, 32767, 5)))
    write(s, "arm_at_start_extreme", b"\x07" + flight(4, euler=(32767, 32767, -32768), rates=(32767, -32768, 32767),
                                                        arm=False, setpoint=(32767, 15707, -32768)))
    # The MOMENT_CMD frame of the README's candump line, plus every protocol frame unrepaired.
    moment = bytes.fromhex("F80177047C0500B4")
    write(s, "real_moment_cmd", b"\x00" + rec("moment", moment, flags=TICK))
    write(s, "all_ids_raw", b"\x00" + b"".join(rec(n, bytes(range(i, i + 8)), flags=0) for n, i in IDX.items()))
    write(s, "bad_dlc_extended", b"\x00" + rec("attitude", b"\x01" * 8, dlc=15, flags=FIX | TICK) +
          bytes([0x5F, 0xFF, 0x08 | TICK]) + b"\xAA" * 8 + raw_id(0x110, b"", dlc=0, flags=TICK))
    write(s, "repeats_and_gaps", b"\x00" + rec("arm", bytes([1, 0, 0, 0, 0, 0, 1, 0])) +
          b"".join(rec("attitude", i16x3((100, 200, 300), c)) + rec("rates", i16x3((1, 2, 3), c), flags=FIX | TICK)
                   for c in (0, 0, 1, 5, 4, 15, 0)))
    write(s, "empty", b"")
    # Raw samples (sensors imu): the IMU pair every tick with one counter, MAG every 10th, one
    # gyro axis clipped (flag bit 4) and an accelerometer at its frame's end.
    imu = rec("arm", bytes([1, 0, 0, 0, 0, 0, 1, 0]))
    for k in range(12):
        gyro = i16x3((120, -32768 if k == 5 else -40, 3), k)
        gyro = gyro[:6] + bytes([gyro[6] | (0x10 if k == 5 else 0)]) + gyro[7:]
        imu += rec("imu_gyro", gyro, flags=FIX | CLOCK)
        imu += rec("imu_accel", i16x3((10, -5, -1961 if k != 7 else 32767), k), flags=FIX | (0 if k % 10 else TICK))
        if k % 10 == 0:
            imu += rec("mag", i16x3((2150, -412, 4330), k // 10), flags=FIX | TICK)
    write(s, "imu_raw_samples", b"\x00" + imu)
    write(s, "imu_raw_samples_flown", b"\x0B" + imu)  # sensors imu (bit 3), armed at start, telemetry


# ---- fuzz_slcan -------------------------------------------------------------------------------
def slcan():
    s = "fuzz_slcan"
    write(s, "moment_cmd", "t1008F80177047C0500B4\r")
    write(s, "session", "S6\rO\rV\rt1108000000000000000A\rT1ABCDE0020102\rr1234\rR1ABCDE005\r\r\aC\r")
    write(s, "timestamped", "t10080102030405060708EA60\rt0000\r")
    write(s, "errors", "t8008\rt1009\rt10081\rtXYZ0\rt100800000000000000001234567890\r\x01\r\a\rt1\a")
    write(s, "lower_hex_lf", "t7ff8deadbeefcafef00d\n\rT1fffffff8ffffffffffffffff\r")
    write(s, "overlong", "t" + "0" * 40 + "\rt1001AB\r")


# ---- fuzz_candump -----------------------------------------------------------------------------
def candump():
    s = "fuzz_candump"
    write(s, "moment_cmd", "(0000000000.001000) vcan0 100#F80177047C0500B4\n")
    write(s, "log", "(0000000000.001000) vcan0 110#0000000000000000\n"
                    "(0000000000.001000) vcan0 111#0000000000000000\n"
                    "(1469439874.299654) can1 1ABCDE00#0102\n"
                    "(0000000012.000600) vcan0 123#\n"
                    "(0000000012.000700) vcan0 321#R\n"
                    "(0000000012.000800) vcan0 321#R4 T\n"
                    "# a comment\n\n   \t\r\n"
                    "(0000000012.000900)\tvcan0   7ff#deadbeef R\r\n")
    write(s, "bad", "0000000000.001000 vcan0 100#00\n"
                    "(0.1) vcan0 100#00\n"
                    "(0000000000.001000) vcan0 100##00\n"
                    "(0000000000.001000) vcan0 800#00\n"
                    "(0000000000.001000) vcan0 100#0\n"
                    "(0000000000.001000) vcan0 100#00.11\n"
                    "(0000000000.001000) vcan0 100#R9\n"
                    "(0000000000.001000) vcan0 100#001122334455667788\n"
                    "(0000000000.001000) vcan0 100#0011_9\n"
                    "(99999999999999999999.999999) vcan0 100#00\n"
                    "(0000000000.001000) vcan0 100#00 X\n")


# ---- fuzz_config ------------------------------------------------------------------------------
def config(sil):
    s = "fuzz_config"
    if sil:
        write(s, "config_default.json", subprocess.run([sil, "--print-config"], check=True,
                                                       capture_output=True, text=True).stdout)
    write(s, "partial.json", '{"controller": "smc", "seed": 7, "noise_dbw": null, "target": [0.1, -0.2, 3.0]}')
    write(s, "q16_can.json", '{"numeric": "q16", "transport": "can", "telemetry_hz": 0, "switching": "sign"}')
    write(s, "bad_key.json", '{"no_such_key": 1}')
    write(s, "bad_type.json", '{"dt": "fast", "substeps": 1.5}')
    write(s, "bad_range.json", '{"dt": -1, "duration": 1e308, "inertia": [0, 1, 2]}')
    write(s, "not_json", '{"dt": 0.001,')
    write(s, "array.json", '[1, 2, 3]')


# ---- fuzz_schedule ----------------------------------------------------------------------------
def schedule():
    s = "fuzz_schedule"
    write(s, "good.txt", "# t phi theta psi\n0 0 0 0\n1.5 0.3 0.7 1.2\n3,0.1;-0.2\t0.5 # comment\n\n")
    write(s, "decreasing.txt", "2 0 0 0\n1 0 0 0\n")
    write(s, "bad_pitch.txt", "0 0 1.5708 0\n")
    write(s, "bad_fields.txt", "0 0 0\n0 0 0 0 0\nnan 0 0 0\ninf 0 0 0\n-1 0 0 0\n")
    write(s, "empty.txt", "# nothing\n")
    write(s, "limits.txt", "0 3.2767 1.5707963267948963 -3.2767\n0 -0 -1.5707 +3.2767\n"
                           "1e7 1e-400 4.9e-324 -2.2250738585072014e-308\n")
    write(s, "crlf_equal_times.txt", "0;0;0;0\r\n0.5,0.1,0.2,0.3\r\n0.5\t-0.1\t-0.2\t-0.3\r\n\r\n")
    write(s, "bad_numbers.txt", "0 0x10 0 0\n0 1e400 0 0\n0 0.1.2 0 0\n+-1 0 0 0\n0 0 infinity 0\n"
                                "0 0 0 -nan\n1e7.1 0 0 0\n0 3.27671 0 0\n0 \x01\x1b[2J 0 0\n")


# ---- fuzz_dronecan_rx: local node byte + 14-byte records (see fuzz_dronecan_rx.cpp) -----------
def dronecan_rx():
    s = "fuzz_dronecan_rx"

    def frame(line, step=0):  # a cansend line "IIIIIIII#DATA" as a raw record
        can_id, d = line.split("#")
        data = bytes.fromhex(d)
        return bytes([step & 0x0F]) + int(can_id, 16).to_bytes(4, "big") + bytes([len(data)]) + data.ljust(8, b"\0")

    def transfer(row, src, dst, prio, length, first, tid, step=0):
        return bytes([0x20 | (step & 0x0F), row, src, dst, prio, length, first, tid]) + b"\0" * 6

    # The design note's vectors (frames of an independent implementation).
    vectors = ["0801550A#0C000000003412C3", "1001550A#70110100550000DF",
               "0803F20A#D3C60002742A0185", "0803F20A#02512F02027EB065", "0804060A#E80F407D4FBFDFC7",
               "0803E814#4A74E80300000081", "0803E814#0000662E6632CD21", "0803E814#346A3B0000380001",
               "0803E814#B4003C0000000021", "0803E814#00E8C841", "10044C1E#FFC0",
               "180B8AFF#F79600020000A082", "180B8AFF#4066736D632E6C22", "180B8AFF#616D6264615F7842",
               "18018AFF#C9"]
    write(s, "vectors_node10", bytes([10]) + b"".join(frame(v) for v in vectors))
    ahrs = vectors[5:10]
    # Repeats, a lost start, a timeout in the middle, another node.
    write(s, "ahrs_faults", bytes([42]) + b"".join(frame(v) for v in ahrs[1:]) +
          frame(ahrs[0]) + frame(ahrs[0]) + frame(ahrs[1]) + frame(ahrs[1]) + frame(ahrs[2], step=9) +
          b"".join(frame(v) for v in ahrs))
    # Whole transfers: GetNodeInfo response 255 B to node 10, GetSet request, anonymous-range type,
    # an ahrs.Solution too long for the tiny reassembler, a multi-frame NodeStatus (overlong).
    write(s, "transfers", bytes([10]) + transfer(6, 20, 0x80, 24, 255, 1, 31) + transfer(7, 127, 0x80, 24, 19, 0, 2) +
          transfer(4, 5, 0, 16, 150, 9, 0) + transfer(1, 20, 0, 8, 29, 3, 1, step=1) + transfer(0, 10, 0, 16, 12, 0, 4))
    # Known-type identifiers with fuzzed tails; anonymous, standard and bad-DLC frames.
    write(s, "known_ids", bytes([10]) + bytes([0x80, 1, 20, 0, 8, 8]) + bytes.fromhex("4A74E80300000081") +
          bytes([0x80, 1, 20, 0, 8, 8]) + bytes.fromhex("0000662E6632CD21") +
          bytes([0x80, 3, 0, 0x2A, 0xBC, 6]) + bytes.fromhex("0102030405C00000") +
          bytes([0x90, 0, 0, 0, 0, 8]) + b"\xC0" * 8 + bytes([0x00, 0x08, 0x01, 0x55, 0x0A, 12]) + b"\xC3" * 8)
    # A full table: four senders' ahrs.Solution within 2 s against the 3-slot reassembler (the
    # fourth refused as tableFull, its states never evicted), then 2.25 s later the fourth again.
    write(s, "table_full", bytes([10]) + b"".join(transfer(1, src, 0, 8, 29, src, 0) for src in (20, 21, 22, 23)) +
          transfer(0, 24, 0, 16, 7, 0, 0) + transfer(1, 23, 0, 8, 29, 23, 1, step=9))
    write(s, "empty", b"")
# ---- fuzz_dronecan_dsdl: selector byte (type: the index in dsdl/types.txt's payload order, see
# fuzz_dronecan_dsdl.cpp) + payload ----------------------------------------------------------------
def dronecan_dsdl():
    s = "fuzz_dronecan_dsdl"
    h = bytes.fromhex
    write(s, "node_status", b"\x00" + h("0C000000003412"))
    write(s, "node_status_maintenance", b"\x00" + h("70110100550000"))
    write(s, "get_node_info_request", b"\x01")
    write(s, "get_node_info_response", b"\x02" + h("0C000000003412" "0102030000000000000000000000" "00")
          + b"\x01\x02" + bytes(range(0x20, 0x30)) + b"\x02\xAA\xBB" + b"org.fsmc.fc")
    write(s, "restart_request", b"\x03" + h("1E1B55CEAC"))
    write(s, "restart_response", b"\x04" + h("80"))
    write(s, "getset_request_real", b"\x05" + h("00020000A040") + b"fsmc.lambda_x")
    write(s, "getset_request_string", b"\x05" + h("000405") + b"hello" + b"name")
    write(s, "getset_response_int", b"\x06" + h("012A00000000000000" "010700000000000000"
                                                  "016400000000000000" "01FFFFFFFFFFFFFFFF") + b"x")
    write(s, "getset_response_none", b"\x06" + h("00000000"))
    write(s, "execute_opcode_request", b"\x07" + h("01FEFFFFFFFFFF"))
    write(s, "execute_opcode_response", b"\x08" + h("00000000000080"))
    write(s, "ahrs_solution", b"\x09" + h("E8030000000000" "662E6632CD346A3B" "00" "003800B4003C" "00"
                                          "00000000E8C8"))
    write(s, "actuator_array_command", b"\x0A" + h("0002742A" "0102512F" "02027EB0"))
    write(s, "esc_raw_command", b"\x0B" + h("E80F407D4FBFDF"))
    write(s, "arming_status", b"\x0C" + h("FF"))
    write(s, "attitude_target", b"\x0D" + struct.pack("<fff", 0.1, -0.2, 1.5))  # roll, pitch, yaw


# ---- fuzz_dronecan_fc: options byte + 14-byte steps (see fuzz_dronecan_fc.cpp) -----------------
def dronecan_fc():
    s = "fuzz_dronecan_fc"
    Q16, ARMED, MOTORS, STATUS_EVERY_TICK, SAVE_FAILS = 0x01, 0x02, 0x04, 0x08, 0x10
    UNITLESS, PEER_COMMANDS, OWN_DEFAULTS = 0x20, 0x40, 0x80
    AHRS, ARMING, TARGET, NODE_INFO, RESTART, OPCODE, GETSET, TIME_SYNC, NODE_STATUS, ESC_STATUS, ALLOCATION = range(11)
    params = bus_params()
    n_params = len(params)  # node::kParams.size(): the harness picks parameter r6 % (n_params + 3)
    P = {name: i for i, name in enumerate(params)}

    def step(kind, *r):
        return bytes([kind] + list(r)).ljust(14, b"\0")

    def raw(line):  # a cansend line "IIIIIIII#DATA" from the tool's port
        can_id, d = line.split("#")
        data = bytes.fromhex(d)
        return step(0, *int(can_id, 16).to_bytes(4, "big"), len(data), *data)

    def known(row, src, prio, data, tail_tid=None):  # an ID of the table, a single-frame tail
        flags = len(data) | (0x10 | (tail_tid << 5) if tail_tid is not None else 0)
        return step(0, 0x80 | row, src, prio, 0, flags, *data)

    def built(kind, *fields, prio=24, peer=False):  # a transfer the harness builds from r6..r13
        return step(2, kind, 1 if peer else 0, prio, 1, 0, *fields)

    def decoded(kind, payload, prio=24):  # a transfer decoded from the payload that follows
        return step(2, kind, 0, prio, 0, len(payload)) + payload

    def fly(n, euler=(10, -8, 30), rates=(4, -2, 6), drift=0):  # n periods with an ahrs.Solution each
        out = b""
        while n > 0:  # at most 8 periods a step
            k = min(n, 8)
            out += step(5, k - 1, 1, *[v & 0xFF for v in euler + rates], drift & 0xFF)
            n -= k
        return out

    def getset(param, tag, v8=0, raw4=b"\0\0\0\0"):
        return built(GETSET, param, tag, v8, *raw4)

    h = bytes.fromhex
    # The design note's frames: GetNodeInfo request, GetSet write of lambda_x, FULLY_ARMED.
    write(s, "vectors", bytes([0]) + raw("18018AFF#C9") + raw("180B8AFF#F79600020000A082") +
          raw("180B8AFF#4066736D632E6C22") + raw("180B8AFF#616D6264615F7842") + raw("10044C1E#FFC0") +
          step(4) + fly(20))
    # Arm, target, fly, retune while flying, a refused write, fly on; float and Q16 (with motors).
    # (fsmc.epsilon_x doubled, lambda_y -inf and 40.5 refused, 2.0 taken, the sensor timeout 5
    # ticks, moment_limit_l halved.)
    # (The harness ticks at most 32 periods an input.)
    session = (built(ARMING, 1) + built(TARGET, 20, 30, 0, 10) + fly(8) +
               getset(P["fsmc.epsilon_x"], 2, 0, b"\x80") + getset(P["fsmc.lambda_y"], 2, 0x80 | 18) +
               getset(P["fsmc.lambda_y"], 2, 0x93) + getset(P["fsmc.lambda_y"], 2, 0x80 | 14) + fly(8, drift=3) +
               getset(P["fsmc.sensor_timeout_ticks"], 1, 0x80 | 5) + getset(P["fsmc.moment_limit_l"], 2, 0, b"\x30") +
               fly(8) + step(3, 0x80, 0) +
               fly(8))
    write(s, "fly_float", bytes([ARMED]) + session)
    write(s, "fly_q16_motors", bytes([Q16 | MOTORS]) + session)
    # Every parameter read by name, then written with each value kind (four seeds: the harness
    # takes at most 96 steps an input).
    write(s, "getset_sweep", bytes([0]) + b"".join(getset(i, 0) for i in range(n_params + 3)) + step(6))
    write(s, "getset_sweep_integers",  # the edge integers
          bytes([0]) + b"".join(getset(i, 1, 0x80 | (i % 16)) for i in range(n_params + 3)) + step(6))
    write(s, "getset_sweep_reals",  # edge reals, booleans, strings
          bytes([0]) + b"".join(getset(i, 2 + (i % 3), 0x80 | (i % 20)) for i in range(n_params + 3)) + step(6))
    write(s, "getset_sweep_bits",
          bytes([0]) + b"".join(getset(i, 2, 0x40, struct.pack("<f", 1.5 + i)) for i in range(n_params)) + step(6))
    # Services: SAVE, a write, restart (good and bad magic), ERASE, opcode and restart as payloads.
    write(s, "services", bytes([ARMED | SAVE_FAILS]) + getset(P["fsmc.delta"], 2, 0, b"\x50") + step(7, 1) +
          getset(P["fsmc.delta"], 2, 0, b"\x70") +
          step(7, 3) + step(7, 0) + step(7, 2) + decoded(OPCODE, h("01FEFFFFFFFFFF")) +
          decoded(RESTART, h("1E1B55CEAC")) + decoded(GETSET, h("00020000A040") + b"fsmc.lambda_x") +
          decoded(NODE_INFO, b"") + built(NODE_INFO) + fly(8))
    # Single frames of every row with valid tails, a lost sensor (failsafe) and NodeStatus each tick.
    write(s, "frames_status", bytes([ARMED | STATUS_EVERY_TICK]) +
          b"".join(known(row, 30 + row, 16, bytes([0xFF, 1, 2, 3, 4, 5, 6]), tail_tid=row & 7) for row in range(16)) +
          known(1, 30, 8, b"\xFF", tail_tid=3) + fly(10) + step(5, 63, 0) + step(3, 0x7F, 0xFF) + step(6) + fly(5))
    # Restart orders: SAVE, ERASE, restart (the built-in configuration again); an accepted restart
    # and a refused one in the same poll (it restarts).
    write(s, "save_erase_restart", bytes([ARMED]) + getset(P["fsmc.delta"], 2, 0, b"\x50") + step(4) + step(7, 1) +
          step(4) + step(7, 2) + step(4) + step(7, 0) + step(4) + getset(P["fsmc.delta"], 2, 0, b"\x50") + step(4) +
          step(7, 0) +
          step(7, 3) + step(4) + fly(4))
    # The node on a shared bus: a time master (two consecutive GlobalTimeSync, then one with 0),
    # another node's NodeStatus, an ESC's esc.Status, a dynamic node ID allocation; arming and a
    # setpoint from node 20 (a command source with PEER_COMMANDS) and from 127; UNITLESS commands;
    # half a second for SafetyState/ArmingStatus and NodeStatus; the vendor ID moved by GetSet;
    # ERASE and a restart to the hooks' own defaults.
    dtid = P["uavcan.dtid-fsmc.AttitudeTarget"]
    shared = (built(TIME_SYNC, 1) + step(4) + built(TIME_SYNC, 0, 0x10, 0, 0, 0, 0x20) + step(4) +
              built(TIME_SYNC, 0, 0x11, 0, 0, 0, 0x40) + step(4) +
              built(NODE_STATUS, 5, 0, 0, 0, 0x04, 0x34, 0x12) + built(ESC_STATUS, 1, 0, 0, 0, 0x10, 0x27, 2, 5) +
              built(ALLOCATION, 42, 0x31, 1, 2, 3) + step(4) +
              built(ARMING, 1, prio=16, peer=True) + built(TARGET, 20, 30, 0, 10, peer=True) + fly(8) +
              built(ARMING, 0, 0, prio=16) + step(3, 0x1E, 0x84) + step(6) +  # 0.5 s later
              getset(dtid, 1, 0, (20123).to_bytes(4, "little")) + built(TARGET, 10, 0, 0, 0) + fly(4) +
              getset(P["fsmc.delta"], 2, 0, b"\x50") + step(7, 2) + step(7, 0) + step(4) + fly(2))
    write(s, "shared_bus", bytes([ARMED | UNITLESS | PEER_COMMANDS | OWN_DEFAULTS]) + shared)
    write(s, "shared_bus_q16", bytes([Q16 | MOTORS | STATUS_EVERY_TICK]) + shared)
    write(s, "empty", b"")
    # sensors imu ("IM" prefix): ahrs.RawIMU (with r2 bit 1 a MagneticFieldStrength2) every period,
    # aligning in 10 samples, then flying; a retune of the estimator; a NaN gyro (a fail-safe
    # sample); a frozen sample (r2 bit 2: the gyro stuck after 10 samples); an ahrs.Solution
    # (ignored); RawIMU and Mag2 as payloads.
    def fly_imu(n, euler=(10, -8, 30), rates=(4, -2, 6), mag=True, frozen=False, bad=None):
        out = b""
        r9, r10 = (0x80 | bad[0], bad[1]) if bad else (0, 0)
        while n > 0:
            k = min(n, 8)
            out += step(5, k - 1, 1 | (2 if mag else 0) | (4 if frozen else 0),
                        *[v & 0xFF for v in euler + rates], r9, r10, 20, 0, 40)
            n -= k
        return out
    imu = (b"IM" + bytes([ARMED]) + fly_imu(12) + getset(P["fsmc.est.accel_weight"], 2, 0x80 | 4) +
           getset(P["fsmc.est.gyro_cutoff"], 2, 0x80 | 8) + fly_imu(6) + fly_imu(1, bad=(1, 19)) + fly_imu(3) +
           fly_imu(8, frozen=True) + fly_imu(2) + built(AHRS, 0, 0, 0, 0, 0, 0, 0, peer=True) +
           decoded(AHRS, bytes(47)) + step(2, AHRS, 0, 16, 2, 7) + bytes([0, 0x00, 0x34, 0x00, 0x00, 0x00, 0xB8]))
    write(s, "imu_fly_float", imu)
    write(s, "imu_fly_q16_motors", b"IM" + bytes([Q16 | MOTORS | ARMED]) + imu[3:])


# ---- fuzz_dronecan_dna: own-ID byte + 14-byte records (see fuzz_dronecan_dna.cpp) --------------
def dronecan_dna():
    s = "fuzz_dronecan_dna"
    POLL = 0x40

    def frame(line, step=0, flags=POLL):  # a cansend line "IIIIIIII#DATA" as a raw record
        can_id, d = line.split("#")
        data = bytes.fromhex(d)
        return bytes([flags | (step & 0x0F)]) + int(can_id, 16).to_bytes(4, "big") + bytes([len(data)]) + data.ljust(8, b"\0")

    def built(case, *fields, step=0, flags=POLL):
        return (bytes([flags | 0x10 | (step & 0x0F), case]) + bytes(fields)).ljust(14, b"\0")

    def tick(step=2):
        return bytes([POLL | 0x20 | step]) + b"\0" * 13

    # The specification's example: the allocatee's three requests to allocator 1.
    write(s, "spec_exchange", bytes([1]) + frame("1EEE8100#0144C08B635E05C0") +
          frame("1EEBE500#00F4BC1096DF11C1", step=5) + frame("1E41E100#00A8BA5447C2", step=2) + tick())
    # A valid transfer of every type taken: Allocation stages 1, 2, 3 (unique ID 2), an allocator's
    # answer (6 bytes of unique ID 0), NodeStatus of the AHRS (20) and an ESC node (30), GetNodeInfo
    # responses (unique ID 2; raw bytes), esc.Status, commands; then time for retries and timeouts.
    write(s, "every_type", bytes([10]) +
          built(0, 1, 6, 0, 2, 0, 0) + built(0, 0, 6, 0, 2, 6, 1, step=2) + built(0, 0, 4, 0, 2, 12, 2, step=2) +
          built(1, 5, 6, 0, 0, 0, 3) +
          built(2, 20, 5, 0, 0, 0, 0, 0, 0) + built(2, 30, 5, 0, 0, 0, 2, 0, 0x12, 0x34) +
          built(3, 20, 13, 0, 2) + built(3, 30, 20, 0, 0x80, 9, 8, 7, 6, 5, 4, 3, 2) +
          built(4, 30, 1, 0, 0x13, 0x88, 64, 4, 60, 45, 3) +
          bytes([0x30, 1, 0x10, 0x00]).ljust(14, b"\0") + bytes([0x30, 9, 0x10, 0x00]).ljust(14, b"\0") +
          b"".join(tick(15) for _ in range(8)))
    # The allocatee alone with the allocator: its requests looped back, answered, followed up.
    write(s, "client_allocates", bytes([10]) + b"".join(tick(2) for _ in range(60)))
    # Malformed payloads of each type.
    write(s, "refusals", bytes([10]) + built(5, 0, 3, 20) + built(5, 1, 2, 20) + built(5, 2, 40, 20) +
          built(5, 3, 1, 20) + frame("1E000100#01020304050607C0") + frame("1EEE8100#C0", flags=0))
    write(s, "empty", b"")


# ---- fuzz_mavlink_parser: chunking byte + a MAVLink byte stream (see fuzz_mavlink_parser.cpp) ----
def mavlink_parser():
    sys.path.insert(0, os.path.join(HERE, "..", "..", "tools"))
    import mavlink_codegen as gen  # the generator's X.25 and message table
    msgs, _, _ = gen.load(os.path.join(HERE, "..", "..", "mavlink", "common.xml"))
    extra = {m.name: m.crc_extra for m in msgs}
    ids = {m.name: m.id for m in msgs}

    def v2(name, payload, seq=0, flags=0, sig=b"", msgid=None, crc_extra=None):
        msgid = ids[name] if msgid is None else msgid
        payload = bytes(payload)
        while len(payload) > 1 and payload[-1] == 0:
            payload = payload[:-1]
        body = bytes([len(payload), flags, 0, seq & 0xFF, 1, 1, msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16]) + payload
        crc = gen.x25(bytes([extra[name] if crc_extra is None else crc_extra]), gen.x25(body))
        return b"\xfd" + body + struct.pack("<H", crc) + sig

    def v1(name, payload, seq=0):
        body = bytes([len(payload), seq & 0xFF, 1, 1, ids[name]]) + bytes(payload)
        return b"\xfe" + body + struct.pack("<H", gen.x25(bytes([extra[name]]), gen.x25(body)))

    s = "fuzz_mavlink_parser"
    hb = struct.pack("<IBBBBB", 5, 2, 3, 0x59, 3, 3)
    write(s, "heartbeat_v2", b"\x00" + v2("HEARTBEAT", hb, seq=239))
    write(s, "heartbeat_v1", b"\x00" + v1("HEARTBEAT", hb, seq=0x4E))
    gcs = (v2("PARAM_REQUEST_LIST", [1, 1], 1) +
           v2("PARAM_REQUEST_READ", struct.pack("<h", -1) + bytes([1, 1]) + b"LAMBDA_X".ljust(16, b"\0"), 2) +
           v2("PARAM_SET", struct.pack("<f", 2.5) + bytes([1, 1]) + b"LAMBDA_X".ljust(16, b"\0") + bytes([9]), 3) +
           v2("COMMAND_LONG", struct.pack("<7fHBBB", 1, 0, 0, 0, 0, 0, 0, 400, 1, 1, 0), 4) +
           v2("COMMAND_LONG", struct.pack("<7fHBBB", 30, 100000, 0, 0, 0, 0, 0, 511, 1, 1, 0), 5) +
           v2("SET_ATTITUDE_TARGET", struct.pack("<I4f4fBBB", 1000, 1, 0, 0, 0, 0, 0, 0, 0.5, 1, 1, 7), 6))
    write(s, "gcs_session", b"\x07" + gcs)
    fc = (v2("SYS_STATUS", struct.pack("<IIIHHhHHHHHHb", 0x2C07, 0x2C07, 0x2C07, 250, 0xFFFF, -1, 0, 0, 0, 0, 0, 0, -1)) +
          v2("ATTITUDE", struct.pack("<I6f", 1234, 0.1, -0.2, 3.0, 0, 0, 0)) +
          v2("ATTITUDE_QUATERNION", struct.pack("<I7f4f", 1234, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0)) +
          v2("ATTITUDE_TARGET", struct.pack("<I4f4fB", 1, 1, 0, 0, 0, 0, 0, 0, 0.5, 64)) +
          v2("SERVO_OUTPUT_RAW", struct.pack("<IHHHHHHHHB", 1, 1500, 1500, 1500, 1500, 0, 0, 0, 0, 0)) +
          v2("STATUSTEXT", bytes([2]) + b"fsmc: IMU lost".ljust(50, b"\0")) +
          v2("AUTOPILOT_VERSION", struct.pack("<QQIIIIHH", 0x2040, 0, 0x00010000, 0, 0, 0, 0, 0) + bytes(24)) +
          v2("COMMAND_ACK", struct.pack("<HBBiBB", 512, 0, 0, 0, 255, 190)) +
          v2("PARAM_VALUE", struct.pack("<fHH", 2.5, 40, 3) + b"LAMBDA_X".ljust(16, b"\0") + bytes([9])) +
          v2("MESSAGE_INTERVAL", struct.pack("<iH", 100000, 30)))
    write(s, "fc_telemetry", b"\x3f" + fc)
    write(s, "fc_telemetry_bytewise", b"\x00" + fc)
    # what the parser skips or refuses, each followed by a good frame
    good = v2("HEARTBEAT", hb, 9)
    unknown = v2("HEARTBEAT", bytes(range(1, 13)), msgid=2, crc_extra=137)  # SYSTEM_TIME: not generated
    signed = v2("HEARTBEAT", hb, flags=1, sig=bytes(13))
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0x40
    long_v1 = b"\xfe\x1d" + bytes(33) + b"\x00\x00"
    write(s, "refusals", b"\x01" + unknown + good + signed + good + bytes(bad_crc) + good + good[:7] + good +
          long_v1 + good + b"\xfd\xfe\x00garbage\xfd" + good + bytes(40))
    write(s, "empty", b"")


if __name__ == "__main__":
    can_frames()
    slcan()
    candump()
    config(sys.argv[1] if len(sys.argv) > 1 else None)
    schedule()
    dronecan_rx()
    dronecan_dsdl()
    dronecan_fc()
    dronecan_dna()
    mavlink_parser()
