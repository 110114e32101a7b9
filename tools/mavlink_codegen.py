#!/usr/bin/env python3
"""C++ codecs for MAVLink messages, generated from MAVLink XML message definitions.

    tools/mavlink_codegen.py --xml mavlink/common.xml --out BUILD/generated/fsmc/mavlink/messages.hpp
    tools/mavlink_codegen.py --xml mavlink/common.xml --print      (one line per message: id, lengths, CRC_EXTRA)
    tools/mavlink_codegen.py --self-test                          (the X.25 check value, a hand-made layout)

The build runs it (firmware/CMakeLists.txt). The XML is MAVLink's own format (mavlink/README.md: a
subset of message_definitions/v1.0/common.xml and minimal.xml); <include> is followed relative to
the including file. For every message it writes a struct (fsmc::mavlink::CamelCase of the XML
name: SYS_STATUS -> SysStatus) with kId, kName, kCrcExtra, kMinLen, kMaxLen, the fields in wire
order with their XML names, encode() and decode(); for every enum entry an inline constexpr of the
smallest unsigned type that holds the enum's values (its XML name); and the table crcExtraFor().

The rules followed (the MAVLink generator's, mavgen / pymavlink's mavparse.py, and the
specification's "Packet Serialization"):
  - Wire order: the fields before <extensions/> sorted by the size of their (element) type,
    largest first, stably (fields of one size keep their XML order); the extension fields after
    them in XML order. An array sorts by its element type's size.
  - kMinLen: the wire length of the fields before <extensions/>; kMaxLen: with the extensions.
  - CRC_EXTRA: the CRC-16/MCRF4XX (X.25) of "NAME " and, for each field before <extensions/> in
    wire order, "type " and "name " (the element type for an array, "uint8_t" for
    uint8_t_mavlink_version), then for an array its length as one byte; folded to 8 bits:
    (crc & 0xFF) ^ (crc >> 8). Extension fields are not part of it.
  - Types: int8_t .. uint64_t, float, double, char; T[N] (N 1..255) -> std::array<T, N>;
    uint8_t_mavlink_version -> uint8_t, defaulting to the XML's <version>.
  - decode() zero-extends a short payload (v2 truncation) and ignores bytes beyond kMaxLen.

Deterministic (messages by ID, enums by name of first appearance, no dates or paths). Python 3
standard library only. Errors (unreadable or malformed XML, an unknown type, a duplicate ID or
name, a payload beyond 255 bytes, an unwritable output): one line on stderr, exit status 1.
"""
import argparse
import os
import re
import sys
import xml.etree.ElementTree as ET

PROG = "mavlink_codegen"

# MAVLink type -> (C++ type, size in bytes)
TYPES = {
    "char": ("char", 1),
    "uint8_t": ("std::uint8_t", 1),
    "int8_t": ("std::int8_t", 1),
    "uint16_t": ("std::uint16_t", 2),
    "int16_t": ("std::int16_t", 2),
    "uint32_t": ("std::uint32_t", 4),
    "int32_t": ("std::int32_t", 4),
    "float": ("float", 4),
    "uint64_t": ("std::uint64_t", 8),
    "int64_t": ("std::int64_t", 8),
    "double": ("double", 8),
}
CPP_KEYWORDS = {
    "alignas", "alignof", "and", "asm", "auto", "bool", "break", "case", "catch", "char", "class",
    "const", "constexpr", "continue", "default", "delete", "do", "double", "else", "enum",
    "explicit", "export", "extern", "false", "float", "for", "friend", "goto", "if", "inline",
    "int", "long", "mutable", "namespace", "new", "noexcept", "not", "nullptr", "operator", "or",
    "private", "protected", "public", "register", "return", "short", "signed", "sizeof", "static",
    "struct", "switch", "template", "this", "throw", "true", "try", "typedef", "typename",
    "union", "unsigned", "using", "virtual", "void", "volatile", "while", "xor",
}
RESERVED_MEMBERS = {"kId", "kName", "kCrcExtra", "kMinLen", "kMaxLen", "encode", "decode"}


class MavError(Exception):
    pass


def x25(data, crc=0xFFFF):
    """CRC-16/MCRF4XX of bytes, continued from crc."""
    for b in data:
        t = (b ^ (crc & 0xFF)) & 0xFF
        t = (t ^ (t << 4)) & 0xFF
        crc = ((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)) & 0xFFFF
    return crc


class Field:
    def __init__(self, name, mtype, array, extension, enum, units, doc):
        self.name = name
        self.mtype = mtype          # the XML's element type ("uint8_t_mavlink_version" kept)
        self.array = array          # 0: scalar
        self.extension = extension
        self.enum = enum
        self.units = units
        self.doc = doc

    @property
    def base(self):
        return "uint8_t" if self.mtype == "uint8_t_mavlink_version" else self.mtype

    @property
    def size(self):
        return TYPES[self.base][1]

    @property
    def wire_len(self):
        return self.size * (self.array or 1)


class Message:
    def __init__(self, msgid, name, doc, fields, source):
        self.id = msgid
        self.name = name
        self.doc = doc
        self.fields = fields        # XML order
        self.source = source
        base = [f for f in fields if not f.extension]
        ext = [f for f in fields if f.extension]
        self.ordered = sorted(base, key=lambda f: f.size, reverse=True) + ext  # sorted() is stable
        self.min_len = sum(f.wire_len for f in base)
        self.max_len = sum(f.wire_len for f in fields)
        crc = x25((name + " ").encode("ascii"))
        for f in self.ordered:
            if f.extension:
                continue
            crc = x25((f.base + " ").encode("ascii"), crc)
            crc = x25((f.name + " ").encode("ascii"), crc)
            if f.array:
                crc = x25(bytes([f.array]), crc)
        self.crc_extra = (crc & 0xFF) ^ (crc >> 8)

    @property
    def cpp_name(self):
        return "".join(p[:1].upper() + p[1:].lower() for p in self.name.split("_") if p)


class Enum:
    def __init__(self, name, doc, bitmask):
        self.name = name
        self.doc = doc
        self.bitmask = bitmask
        self.entries = []           # (name, value, doc)


def text_of(el):
    if el is None or el.text is None:
        return ""
    return " ".join(el.text.split())


def parse_int(s, what):
    try:
        return int(s, 0)
    except (TypeError, ValueError):
        raise MavError(f"{what}: '{s}' is not an integer")


def parse_file(path, state, seen):
    real = os.path.realpath(path)
    if real in seen:
        return
    seen.add(real)
    try:
        root = ET.parse(path).getroot()
    except OSError as e:
        raise MavError(f"{path}: cannot read: {e.strerror}")
    except ET.ParseError as e:
        raise MavError(f"{path}: not well-formed XML: {e}")
    if root.tag != "mavlink":
        raise MavError(f"{path}: the root element is <{root.tag}>, not <mavlink>")
    rel = os.path.basename(path)
    for inc in root.findall("include"):
        parse_file(os.path.join(os.path.dirname(path), text_of(inc)), state, seen)
    ver = root.find("version")
    if ver is not None and state.get("version") is None:
        state["version"] = parse_int(text_of(ver), f"{rel}: <version>")
    for enums in root.findall("enums"):
        for e in enums.findall("enum"):
            name = e.get("name") or ""
            if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name):
                raise MavError(f"{rel}: enum name '{name}' is not an upper-case identifier")
            en = state["enums"].get(name)
            if en is None:
                en = Enum(name, text_of(e.find("description")), e.get("bitmask") == "true")
                state["enums"][name] = en
                state["enum_order"].append(name)
            for entry in e.findall("entry"):
                ename = entry.get("name") or ""
                if not re.fullmatch(r"[A-Z][A-Z0-9_]*", ename):
                    raise MavError(f"{rel}: enum {name}: entry name '{ename}' is not an upper-case identifier")
                value = parse_int(entry.get("value"), f"{rel}: {ename}")
                if value < 0 or value >= 1 << 64:
                    raise MavError(f"{rel}: {ename}: value {value} outside 0 .. 2^64-1")
                if ename in state["entry_names"]:
                    raise MavError(f"{rel}: enum entry {ename} defined twice")
                state["entry_names"].add(ename)
                en.entries.append((ename, value, text_of(entry.find("description"))))
    for msgs in root.findall("messages"):
        for m in msgs.findall("message"):
            state["messages"].append(parse_message(m, rel))


def parse_message(m, rel):
    name = m.get("name") or ""
    if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name):
        raise MavError(f"{rel}: message name '{name}' is not an upper-case identifier")
    msgid = parse_int(m.get("id"), f"{rel}: {name}: id")
    if msgid < 0 or msgid > 0xFFFFFF:
        raise MavError(f"{rel}: {name}: id {msgid} outside 0 .. 16777215 (24 bits)")
    fields = []
    extension = False
    names = set()
    for child in m:
        if child.tag == "extensions":
            extension = True
            continue
        if child.tag != "field":
            continue
        fname = child.get("name") or ""
        ftype = child.get("type") or ""
        if not re.fullmatch(r"[a-z_][a-z0-9_]*", fname):
            raise MavError(f"{rel}: {name}: field name '{fname}' is not a lower-case identifier")
        if fname in CPP_KEYWORDS or fname in RESERVED_MEMBERS:
            raise MavError(f"{rel}: {name}: field name '{fname}' is a C++ keyword or a generated member")
        if fname in names:
            raise MavError(f"{rel}: {name}: field '{fname}' twice")
        names.add(fname)
        mt = re.fullmatch(r"([a-z0-9_]+)(?:\[(\d+)\])?", ftype)
        if not mt or (mt.group(1) not in TYPES and mt.group(1) != "uint8_t_mavlink_version"):
            raise MavError(f"{rel}: {name}.{fname}: unknown type '{ftype}'")
        base, arr = mt.group(1), int(mt.group(2) or 0)
        if mt.group(2) is not None and not 1 <= arr <= 255:
            raise MavError(f"{rel}: {name}.{fname}: array length {arr} outside 1 .. 255")
        if base == "uint8_t_mavlink_version" and (arr or extension):
            raise MavError(f"{rel}: {name}.{fname}: uint8_t_mavlink_version must be a plain field")
        fields.append(Field(fname, base, arr, extension, child.get("enum"), child.get("units"),
                            " ".join((child.text or "").split())))
    if not fields:
        raise MavError(f"{rel}: {name}: no fields")
    msg = Message(msgid, name, text_of(m.find("description")), fields, rel)
    if msg.max_len > 255:
        raise MavError(f"{rel}: {name}: payload of {msg.max_len} bytes, more than 255")
    return msg


def load(xml_path):
    state = {"enums": {}, "enum_order": [], "entry_names": set(), "messages": [], "version": None}
    parse_file(xml_path, state, set())
    by_id, by_name, by_cpp = {}, {}, {}
    for m in state["messages"]:
        for table, key, what in ((by_id, m.id, "ID"), (by_name, m.name, "name"), (by_cpp, m.cpp_name, "C++ name")):
            if key in table:
                raise MavError(f"{m.source}: {m.name}: {what} {key} already taken by {table[key].name}")
            table[key] = m
    for m in state["messages"]:
        for f in m.fields:
            if f.enum and f.enum not in state["enums"]:
                raise MavError(f"{m.source}: {m.name}.{f.name}: enum {f.enum} is not defined")
    msgs = sorted(state["messages"], key=lambda m: m.id)
    enums = [state["enums"][n] for n in state["enum_order"]]
    return msgs, enums, state["version"] if state["version"] is not None else 0


def cpp_type(f):
    t = TYPES[f.base][0]
    return f"std::array<{t}, {f.array}>" if f.array else t


def enum_type(en):
    top = max((v for _, v, _ in en.entries), default=0)
    for bits, t in ((8, "std::uint8_t"), (16, "std::uint16_t"), (32, "std::uint32_t")):
        if top < 1 << bits:
            return t
    return "std::uint64_t"


def comment(text, indent, width=100):
    words = text.split()
    lines, cur = [], ""
    for w in words:
        if cur and len(indent) + 4 + len(cur) + 1 + len(w) > width:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(cur)
    return [f"{indent}/// {line}" for line in lines]


def field_doc(f):
    extra = []
    if f.units:
        extra.append(f"[{f.units}]")
    if f.enum:
        extra.append(f"({f.enum})")
    if f.extension:
        extra.append("(extension)")
    return " ".join([f.doc] + extra).strip()


def render(msgs, enums, version):
    out = []
    w = out.append
    w("// Generated by tools/mavlink_codegen.py from mavlink/*.xml (MAVLink message definitions). Do not edit.")
    w("#pragma once")
    w("")
    w("#include <array>")
    w("#include <cstddef>")
    w("#include <cstdint>")
    w("#include <cstring>")
    w("")
    w('#include "fsmc/mavlink/wire.hpp"')
    w("")
    w("namespace fsmc::mavlink {")
    w("")
    w(f"/// The definitions' <version> (HEARTBEAT.mavlink_version).")
    w(f"inline constexpr std::uint8_t kMavlinkVersion = {version};")
    w("")
    for en in enums:
        t = enum_type(en)
        w(f"// enum {en.name}{' (bitmask)' if en.bitmask else ''}")
        out.extend(comment(en.doc, ""))
        for name, value, doc in en.entries:
            out.extend(comment(doc, ""))
            w(f"inline constexpr {t} {name} = {value}U;")
        w("")
    for m in msgs:
        n = m.cpp_name
        out.extend(comment(f"{m.name} (#{m.id}): {m.doc}", ""))
        w(f"struct {n} {{")
        w(f"    static constexpr std::uint32_t kId = {m.id};")
        w(f'    static constexpr const char* kName = "{m.name}";')
        w(f"    static constexpr std::uint8_t kCrcExtra = {m.crc_extra};")
        w(f"    static constexpr std::uint8_t kMinLen = {m.min_len};  ///< without the extension fields")
        w(f"    static constexpr std::uint8_t kMaxLen = {m.max_len};  ///< with them")
        w("")
        for f in m.ordered:
            out.extend(comment(field_doc(f), "    "))
            init = "{}" if f.array else ("kMavlinkVersion" if f.mtype == "uint8_t_mavlink_version" else "0")
            w(f"    {cpp_type(f)} {f.name} = {init};" if not f.array else f"    {cpp_type(f)} {f.name}{init};")
        w("")
        w("    /// The fields in wire order into payload[0, kMaxLen), untruncated; returns kMaxLen.")
        w("    std::size_t encode(std::uint8_t* payload) const noexcept {")
        off = 0
        for f in m.ordered:
            t = TYPES[f.base][0]
            if f.array:
                w(f"        for (std::size_t i = 0; i < {f.array}; ++i) wire::put<{t}>(payload + {off} + {f.size} * i, {f.name}[i]);")
            else:
                w(f"        wire::put<{t}>(payload + {off}, {f.name});")
            off += f.wire_len
        w("        return kMaxLen;")
        w("    }")
        w("    /// A payload of `len` bytes (as received: a short one is zero-extended, bytes beyond")
        w("    /// kMaxLen are ignored) into `out`; false only for a null payload with len > 0.")
        w(f"    static bool decode(const std::uint8_t* payload, std::size_t len, {n}& out) noexcept {{")
        w("        if (payload == nullptr && len > 0) return false;")
        w("        std::array<std::uint8_t, kMaxLen> b{};")
        w("        if (len > kMaxLen) len = kMaxLen;")
        w("        if (len > 0) std::memcpy(b.data(), payload, len);")
        off = 0
        for f in m.ordered:
            t = TYPES[f.base][0]
            if f.array:
                w(f"        for (std::size_t i = 0; i < {f.array}; ++i) out.{f.name}[i] = wire::get<{t}>(b.data() + {off} + {f.size} * i);")
            else:
                w(f"        out.{f.name} = wire::get<{t}>(b.data() + {off});")
            off += f.wire_len
        w("        return true;")
        w("    }")
        w("};")
        w("")
    w("/// What a frame's checksum and length checks need of a message.")
    w("struct MessageInfo {")
    w("    std::uint32_t id;")
    w("    std::uint8_t crcExtra;")
    w("    std::uint8_t minLen;")
    w("    std::uint8_t maxLen;")
    w("    const char* name;")
    w("};")
    w("")
    w("/// Every generated message, by ID.")
    w(f"inline constexpr std::array<MessageInfo, {len(msgs)}> kMessages = {{{{")
    for m in msgs:
        w(f"    {{{m.cpp_name}::kId, {m.cpp_name}::kCrcExtra, {m.cpp_name}::kMinLen, {m.cpp_name}::kMaxLen, {m.cpp_name}::kName}},")
    w("}};")
    w("")
    w("/// The table's entry for a message ID, or nullptr for an ID not generated.")
    w("[[nodiscard]] constexpr const MessageInfo* messageInfo(std::uint32_t msgid) noexcept {")
    w("    std::size_t lo = 0, hi = kMessages.size();")
    w("    while (lo < hi) {  // binary search: kMessages is sorted by ID")
    w("        const std::size_t mid = lo + (hi - lo) / 2;")
    w("        if (kMessages[mid].id == msgid) return &kMessages[mid];")
    w("        if (kMessages[mid].id < msgid) lo = mid + 1; else hi = mid;")
    w("    }")
    w("    return nullptr;")
    w("}")
    w("")
    w("/// CRC_EXTRA and the payload lengths of a message ID; false for an ID not generated.")
    w("[[nodiscard]] constexpr bool crcExtraFor(std::uint32_t msgid, std::uint8_t& crcExtra, std::uint8_t& minLen,")
    w("                                         std::uint8_t& maxLen) noexcept {")
    w("    const MessageInfo* m = messageInfo(msgid);")
    w("    if (m == nullptr) return false;")
    w("    crcExtra = m->crcExtra;")
    w("    minLen = m->minLen;")
    w("    maxLen = m->maxLen;")
    w("    return true;")
    w("}")
    w("")
    w("/// Decodes a payload of message `msgid` into its struct and calls f(const Msg&); false for")
    w("/// an ID not generated.")
    w("template <class F>")
    w("bool visitPayload(std::uint32_t msgid, const std::uint8_t* payload, std::size_t len, F&& f) noexcept {")
    w("    switch (msgid) {")
    for m in msgs:
        w(f"        case {m.cpp_name}::kId: {{")
        w(f"            {m.cpp_name} msg{{}};")
        w(f"            if (!{m.cpp_name}::decode(payload, len, msg)) return false;")
        w("            f(static_cast<const " + m.cpp_name + "&>(msg));")
        w("            return true;")
        w("        }")
    w("        default:")
    w("            return false;")
    w("    }")
    w("}")
    w("")
    w("}  // namespace fsmc::mavlink")
    w("")
    w("/// X(Type) for every generated message, by ID.")
    w("#define FSMC_MAVLINK_MESSAGES(X) " + " ".join(f"X({m.cpp_name})" for m in msgs))
    w("")
    return "\n".join(out)


def self_test():
    ok = True
    if x25(b"123456789") != 0x6F91:
        print(f"{PROG}: self-test: CRC-16/MCRF4XX('123456789') = 0x{x25(b'123456789'):04X}, not 0x6F91", file=sys.stderr)
        ok = False
    return ok


def main(argv=None):
    ap = argparse.ArgumentParser(prog=PROG, description="MAVLink XML -> fsmc/mavlink/messages.hpp")
    ap.add_argument("--xml", help="the top definitions file (its <include>s are followed)")
    ap.add_argument("--out", help="the header to write (only rewritten when its content changes)")
    ap.add_argument("--print", action="store_true", help="list the messages: name, id, min/max length, CRC_EXTRA")
    ap.add_argument("--self-test", action="store_true", help="check the CRC against its check value")
    args = ap.parse_args(argv)
    if args.self_test:
        if not self_test():
            return 1
        print(f"{PROG}: self-test passed")
        if not args.xml:
            return 0
    if not args.xml or not (args.out or args.print):
        print(f"{PROG}: need --xml FILE and --out FILE or --print (see --help)", file=sys.stderr)
        return 1
    try:
        msgs, enums, version = load(args.xml)
        if args.print:
            for m in msgs:
                print(f"{m.name} id={m.id} min_len={m.min_len} max_len={m.max_len} crc_extra={m.crc_extra}")
        if args.out:
            text = render(msgs, enums, version)
            try:
                with open(args.out, encoding="utf-8") as f:
                    if f.read() == text:
                        return 0
            except OSError:
                pass
            try:
                os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
                tmp = args.out + ".tmp"
                with open(tmp, "w", encoding="utf-8") as f:
                    f.write(text)
                os.replace(tmp, args.out)
            except OSError as e:
                raise MavError(f"cannot write {args.out}: {e.strerror}")
    except MavError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
