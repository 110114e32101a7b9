#!/usr/bin/env python3
"""A minimal ground station for the tests: MAVLink 2 over UDP, Python standard library only.

It is independent of the C++ endpoint on purpose: the message layouts and each message's
CRC_EXTRA are computed here from the MAVLink XML definitions (the repository's mavlink/ folder),
the way the MAVLink generator does it (fields sorted by type size, largest first, extensions
after in XML order; CRC_EXTRA = the X.25 CRC of "NAME " and each base field's "type name "
(and its array length as one byte), folded to 8 bits), and every frame is checked with them.

It listens on a UDP port, as QGroundControl does on 14550, answers the address the vehicle's
packets come from, and prints what it got as one JSON object on stdout when the vehicle has been
quiet for --idle seconds (or --timeout passed):

  gcs_client.py --definitions mavlink/ --port-file P [--request-params] [--set NAME=VALUE@MS]
                [--command ID:P1,...,P7] [--idle 1.0] [--timeout 30]

  --port N            listen here (0, the default: an ephemeral port, written to --port-file)
  --port-file FILE    write the port listened on into FILE (for a script that starts the vehicle)
  --request-params    on the first HEARTBEAT: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by
                      index for any the list did not bring (up to three rounds)
  --set NAME=VALUE@MS PARAM_SET NAME to VALUE (REAL32, or INT32 when the list said so) once a
                      message with time_boot_ms >= MS came (after the list, with --request-params)
  --command ID:P1,..  COMMAND_LONG with command ID (and params 1..7) on the first HEARTBEAT

JSON: "messages" (name -> count), "frames", "bytes", "bad_crc", "unknown_ids", "v1_frames",
"garbage_bytes", "lost" (by the sender's sequence numbers), "vehicle" (sysid, compid),
"first_time_boot_ms"/"last_time_boot_ms" (ATTITUDE's), "last" (name -> the last message's
fields), "params" (name -> value, type, index), "param_count" (as the vehicle announced it),
"set" (the write: sent_after_ms, the last time_boot_ms seen before it was sent; "answer", the
PARAM_VALUE that echoed it; answered_by_ms, the first time_boot_ms seen after the answer),
"acks" (COMMAND_ACKs), "wall_s" (from the first datagram to the last).
"""

import argparse
import json
import os
import socket
import struct
import sys
import time
import xml.etree.ElementTree as ET

TYPES = {  # MAVLink type -> (struct code, size)
    "float": ("f", 4), "double": ("d", 8), "char": ("c", 1),
    "int8_t": ("b", 1), "uint8_t": ("B", 1), "int16_t": ("h", 2), "uint16_t": ("H", 2),
    "int32_t": ("i", 4), "uint32_t": ("I", 4), "int64_t": ("q", 8), "uint64_t": ("Q", 8),
}

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


def x25(data, crc=0xFFFF):
    """CRC-16/MCRF4XX (MAVLink's X.25 checksum) of `data` from `crc`."""
    for b in data:
        t = (b ^ crc) & 0xFF
        t = (t ^ (t << 4)) & 0xFF
        crc = ((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)) & 0xFFFF
    return crc


class Field:
    def __init__(self, name, xml_type):
        self.name = name
        base, length = xml_type, 0
        if "[" in xml_type:
            base, rest = xml_type.split("[", 1)
            length = int(rest.rstrip("]"))
        if base == "uint8_t_mavlink_version":
            base = "uint8_t"
        if base == "array":
            base = "int8_t"
        if base not in TYPES and base + "_t" in TYPES:
            base += "_t"
        if base not in TYPES:
            raise ValueError("unknown MAVLink type '%s'" % xml_type)
        self.type, self.array = base, length
        self.size = TYPES[base][1]
        self.wire = self.size * max(1, length)


class Message:
    def __init__(self, elem):
        self.name = elem.get("name")
        self.id = int(elem.get("id"))
        base, ext, in_ext = [], [], False
        for child in elem:
            if child.tag == "extensions":
                in_ext = True
            elif child.tag == "field":
                (ext if in_ext else base).append(Field(child.get("name"), child.get("type")))
        # The wire order: base fields by type size, largest first (stable), then the extensions.
        self.base = sorted(base, key=lambda f: -f.size)
        self.fields = self.base + ext
        self.length = sum(f.wire for f in self.fields)
        crc = x25((self.name + " ").encode())
        for f in self.base:
            crc = x25((f.type + " ").encode(), crc)
            crc = x25((f.name + " ").encode(), crc)
            if f.array:
                crc = x25(bytes([f.array]), crc)
        self.crc_extra = (crc & 0xFF) ^ (crc >> 8)

    def decode(self, payload):
        p = payload + bytes(max(0, self.length - len(payload)))  # v2: zero-extended
        out, off = {}, 0
        for f in self.fields:
            code = TYPES[f.type][0]
            if f.type == "char":
                raw = p[off:off + f.wire]
                out[f.name] = raw.split(b"\0", 1)[0].decode("latin-1")
            elif f.array:
                out[f.name] = list(struct.unpack_from("<%d%s" % (f.array, code), p, off))
            else:
                v = struct.unpack_from("<" + code, p, off)[0]
                out[f.name] = v
            off += f.wire
        return out

    def encode(self, values):
        parts = []
        for f in self.fields:
            v = values.get(f.name, 0)
            code = TYPES[f.type][0]
            if f.type == "char":
                b = v.encode("latin-1") if isinstance(v, str) else bytes(v)
                parts.append(b[:f.wire] + bytes(f.wire - min(len(b), f.wire)))
            elif f.array:
                vals = list(v) + [0] * (f.array - len(v))
                parts.append(struct.pack("<%d%s" % (f.array, code), *vals))
            else:
                parts.append(struct.pack("<" + code, v))
        payload = b"".join(parts)
        return payload.rstrip(b"\0") or b"\0"  # v2: trailing zeros cut, at least one byte


def load_definitions(folder):
    """Every message of the XML files in `folder` (and the files they include)."""
    messages, seen = {}, set()

    def read(path):
        path = os.path.realpath(path)
        if path in seen:
            return
        seen.add(path)
        root = ET.parse(path).getroot()
        for inc in root.findall("include"):
            read(os.path.join(os.path.dirname(path), inc.text.strip()))
        for m in root.iter("message"):
            msg = Message(m)
            messages[msg.id] = msg

    files = sorted(f for f in os.listdir(folder) if f.endswith(".xml"))
    if not files:
        raise SystemExit("gcs_client: error: no .xml file in %s" % folder)
    for f in files:
        read(os.path.join(folder, f))
    return messages


class Station:
    def __init__(self, args, defs):
        self.args, self.defs = args, defs
        self.by_name = {m.name: m for m in defs.values()}
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(("127.0.0.1" if args.loopback else "0.0.0.0", args.port))
        self.port = self.sock.getsockname()[1]
        self.peer = None
        self.seq = 0
        self.buf = b""
        self.r = {"port": self.port, "frames": 0, "bytes": 0, "bad_crc": 0, "unknown_ids": {}, "v1_frames": 0,
                  "garbage_bytes": 0, "lost": 0, "messages": {}, "vehicle": None, "first_time_boot_ms": None,
                  "last_time_boot_ms": None, "last": {}, "params": {}, "param_count": None, "param_values": 0,
                  "acks": [], "set": None, "wall_s": 0.0}
        self.last_seq = None
        self.time_ms = None  # the newest time_boot_ms seen
        self.listed = False
        self.list_sent_at = None
        self.last_param_at = None
        self.rounds = 0
        self.commanded = False
        self.set_spec = None
        if args.set:
            name, rest = args.set.split("=", 1)
            value, _, at = rest.partition("@")
            self.set_spec = {"name": name, "value": float(value), "at_ms": int(at or 0), "sent": False}

    # ---- sending
    def send(self, name, **values):
        if self.peer is None:
            return
        m = self.by_name[name]
        payload = m.encode(values)
        hdr = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, self.seq & 0xFF, self.args.sysid,
                          self.args.compid, m.id & 0xFFFF, m.id >> 16)
        crc = x25(hdr[1:] + payload)
        crc = x25(bytes([m.crc_extra]), crc)
        self.sock.sendto(hdr + payload + struct.pack("<H", crc), self.peer)
        self.seq += 1

    def target(self):
        v = self.r["vehicle"] or {"sysid": 1, "compid": 1}
        return v["sysid"], v["compid"]

    # ---- receiving
    def feed(self, data):
        self.buf += data
        b = self.buf
        i = 0
        while i < len(b):
            if b[i] not in (0xFD, 0xFE):
                self.r["garbage_bytes"] += 1
                i += 1
                continue
            v2 = b[i] == 0xFD
            hlen = 10 if v2 else 6
            if len(b) - i < hlen:
                break
            plen = b[i + 1]
            sig = 13 if v2 and (b[i + 2] & 0x01) else 0
            total = hlen + plen + 2 + sig
            if len(b) - i < total:
                break
            if v2:
                seq, sysid, compid = b[i + 4], b[i + 5], b[i + 6]
                msgid = b[i + 7] | (b[i + 8] << 8) | (b[i + 9] << 16)
            else:
                seq, sysid, compid, msgid = b[i + 2], b[i + 3], b[i + 4], b[i + 5]
            m = self.defs.get(msgid)
            if m is None:
                key = str(msgid)
                self.r["unknown_ids"][key] = self.r["unknown_ids"].get(key, 0) + 1
                i += total
                continue
            crc = x25(b[i + 1:i + hlen + plen])
            crc = x25(bytes([m.crc_extra]), crc)
            if crc != struct.unpack_from("<H", b, i + hlen + plen)[0]:
                self.r["bad_crc"] += 1
                self.r["garbage_bytes"] += 1
                i += 1
                continue
            if not v2:
                self.r["v1_frames"] += 1
            payload = bytes(b[i + hlen:i + hlen + plen])
            i += total
            self.frame(seq, sysid, compid, m, m.decode(payload))
        self.buf = b[i:]

    def frame(self, seq, sysid, compid, m, fields):
        r = self.r
        r["frames"] += 1
        if self.last_seq is not None:
            r["lost"] += (seq - self.last_seq - 1) & 0xFF
        self.last_seq = seq
        r["messages"][m.name] = r["messages"].get(m.name, 0) + 1
        r["last"][m.name] = fields
        if "time_boot_ms" in fields:
            self.time_ms = fields["time_boot_ms"]
            if m.name == "ATTITUDE":
                if r["first_time_boot_ms"] is None:
                    r["first_time_boot_ms"] = self.time_ms
                r["last_time_boot_ms"] = self.time_ms
            s = r["set"]
            if s is not None and s.get("answer") is not None and s.get("answered_by_ms") is None:
                s["answered_by_ms"] = self.time_ms
        if m.name == "HEARTBEAT":
            if r["vehicle"] is None:
                r["vehicle"] = {"sysid": sysid, "compid": compid}
            self.on_heartbeat()
        elif m.name == "PARAM_VALUE":
            r["param_values"] += 1
            r["param_count"] = fields["param_count"]
            r["params"][fields["param_id"]] = {"value": fields["param_value"], "type": fields["param_type"],
                                               "index": fields["param_index"]}
            self.last_param_at = time.monotonic()
            s = r["set"]
            if s is not None and s.get("answer") is None and fields["param_id"] == s["name"]:
                s["answer"] = {"value": fields["param_value"], "type": fields["param_type"],
                               "index": fields["param_index"]}
        elif m.name == "COMMAND_ACK":
            r["acks"].append({"command": fields["command"], "result": fields["result"]})
        self.maybe_set()

    def on_heartbeat(self):
        sysid, compid = self.target()
        if self.args.request_params and not self.listed:
            self.listed = True
            self.list_sent_at = time.monotonic()
            self.send("PARAM_REQUEST_LIST", target_system=sysid, target_component=compid)
        if self.args.command and not self.commanded:
            self.commanded = True
            cmd, _, ps = self.args.command.partition(":")
            p = [float(x) for x in ps.split(",")] if ps else []
            p += [0.0] * (7 - len(p))
            self.send("COMMAND_LONG", target_system=sysid, target_component=compid, command=int(cmd),
                      confirmation=0, **{"param%d" % (k + 1): p[k] for k in range(7)})

    def list_complete(self):
        n = self.r["param_count"]
        return n is not None and len({p["index"] for p in self.r["params"].values()}) >= n

    def maybe_set(self):
        s = self.set_spec
        if s is None or s["sent"] or self.time_ms is None or self.time_ms < s["at_ms"]:
            return
        if self.args.request_params and not self.list_complete():
            return
        known = self.r["params"].get(s["name"])
        ptype = known["type"] if known else MAV_PARAM_TYPE_REAL32
        value = s["value"]
        if ptype == MAV_PARAM_TYPE_INT32 and self.args.int_encoding == "bytewise":
            value = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        elif ptype == MAV_PARAM_TYPE_INT32:
            value = float(int(value))
        sysid, compid = self.target()
        self.send("PARAM_SET", target_system=sysid, target_component=compid, param_id=s["name"],
                  param_value=value, param_type=ptype)
        s["sent"] = True
        self.r["set"] = {"name": s["name"], "value": s["value"], "type": ptype, "sent_after_ms": self.time_ms,
                         "answer": None, "answered_by_ms": None}

    def fill_missing(self):
        """Ask by index for the parameters the list did not bring (UDP may lose some)."""
        if not self.listed or self.list_complete() or self.rounds >= 3 or self.r["param_count"] is None:
            return
        if self.last_param_at is None or time.monotonic() - self.last_param_at < 0.3:
            return
        self.rounds += 1
        have = {p["index"] for p in self.r["params"].values()}
        sysid, compid = self.target()
        for k in range(self.r["param_count"]):
            if k not in have:
                self.send("PARAM_REQUEST_READ", target_system=sysid, target_component=compid, param_id="",
                          param_index=k)
        self.last_param_at = time.monotonic()

    def run(self):
        start = time.monotonic()
        first = last = None
        self.sock.settimeout(0.05)
        while True:
            now = time.monotonic()
            if now - start > self.args.timeout:
                break
            if last is not None and now - last > self.args.idle:
                break
            try:
                data, addr = self.sock.recvfrom(65536)
            except socket.timeout:
                self.fill_missing()
                continue
            if self.peer is None:
                self.peer = addr
            if addr != self.peer:
                continue
            last = time.monotonic()
            if first is None:
                first = last
            self.r["bytes"] += len(data)
            self.feed(data)
            self.fill_missing()
        if first is not None:
            self.r["wall_s"] = last - first
        return self.r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--definitions", required=True, help="folder of MAVLink XML definitions")
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--port-file")
    ap.add_argument("--loopback", action="store_true", help="listen on 127.0.0.1 only")
    ap.add_argument("--idle", type=float, default=1.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--sysid", type=int, default=255, help="this ground station's system ID")
    ap.add_argument("--compid", type=int, default=190, help="MAV_COMP_ID_MISSIONPLANNER")
    ap.add_argument("--request-params", action="store_true")
    ap.add_argument("--set")
    ap.add_argument("--int-encoding", choices=["bytewise", "cast"], default="bytewise")
    ap.add_argument("--command")
    ap.add_argument("--print-crc-extra", action="store_true", help="print NAME ID CRC_EXTRA LENGTH and exit")
    args = ap.parse_args()
    defs = load_definitions(args.definitions)
    if args.print_crc_extra:
        for mid in sorted(defs):
            m = defs[mid]
            print(m.name, m.id, m.crc_extra, m.length)
        return 0
    st = Station(args, defs)
    if args.port_file:
        tmp = args.port_file + ".tmp"
        with open(tmp, "w") as f:
            f.write("%d\n" % st.port)
        os.replace(tmp, args.port_file)
    json.dump(st.run(), sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
