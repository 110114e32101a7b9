#!/usr/bin/env python3
"""C++ codecs for DroneCAN (UAVCAN v0) DSDL data types, generated from their .uavcan files.

    tools/dsdl_codegen.py --root dsdl --list dsdl/types.txt --out BUILD/generated/fsmc/dronecan/types.hpp
    tools/dsdl_codegen.py --root DIR TYPE... --out FILE          (the types named on the command line)
    tools/dsdl_codegen.py --root dsdl --list dsdl/types.txt --names   (print each type's C++ name)

The build runs it (firmware/CMakeLists.txt): the definitions are parsed by tools/dsdl_signature.py
(the one DSDL parser of the project, which also computes the signatures); this file only writes
C++. For every listed type and every type it nests it writes a plain struct: the fields in DSDL
order, the constants, the data type ID, the data type signature and the CRC-16 seed, the maximum
length, and its codec, `encodeFields`/`decodeFields`, which calls the bit writer and reader of
firmware/include/fsmc/dronecan/dsdl.hpp. `encode`/`decode` (firmware/include/fsmc/dronecan/
codec.hpp) run them on a whole payload.

The rules followed (DroneCAN specification, "Data structure description language"):
  - C++ types: bool; uintN -> the smallest std::uintK_t (K = 8, 16, 32, 64) that holds N bits,
    intN -> std::intK_t; float16 and float32 -> float, float64 -> double; T[N] -> std::array<T, N>;
    T[<=N] -> BoundedArray<T, N>; a nested type -> its struct; voidN -> no member. A union is a
    struct with a `tag` (enum class Tag) and one member per field, of which only the tagged one
    travels.
  - Cast modes: every field is written with its own (saturated unless the DSDL says truncated):
    integers clamp or keep their low bits, float16 rounds (ties away from zero) and overflows to
    the largest finite value or to infinity, as dsdl.hpp implements.
  - Dynamic arrays carry a length prefix of ceil(log2(N + 1)) bits, except under the tail array
    optimisation: the last field of the top-level type, when the item's minimum length is at least
    8 bits, has no prefix and takes every item the payload holds. The optimisation reaches into the
    last field of a nested type, the last item of an array and a union's field when these are
    last in the top-level type (each codec takes a template flag Tao: true at the top level).
  - A union carries a tag of ceil(log2(number of fields)) bits, the field's index.
  - kMaxBits / kMaxBytes: the longest encoding with every length prefix counted (the figure the
    DSDL tools give). The tail array optimisation's "minimum length of an item" is the
    specification's: a dynamic array counts 0 bits (dsdl_signature.py, Field.min_bits).
  - kSignature: the data type signature (CRC-64-WE, dsdl_signature.py); kCrcSeed: the
    CRC-16-CCITT-FALSE of the signature's 8 bytes (least significant first), the value the
    transfer CRC of a multi-frame transfer continues from.

Names: a type "a.b.ns.Name" is the struct NsName (the last namespace, capitalised at each
underscore, then the type's name); a type of a root namespace or of uavcan.protocol keeps its
short name (uavcan.protocol.NodeStatus -> NodeStatus, uavcan.protocol.param.GetSet -> ParamGetSet,
uavcan.equipment.ahrs.Solution -> AhrsSolution, fsmc.AttitudeTarget -> AttitudeTarget). A service's
parts are its members Request and Response. Fields keep their DSDL names (a C++ keyword gets a
trailing underscore); a constant NAME_X is kNameX; a dynamic array `f` has its capacity kMaxF; a
union's field `f` is Tag::F and is made with makeF(value). Two types with one C++ name, or a name
that collides with a generated member, are refused.

Deterministic: the same definitions and list give the same bytes (types in dependency order, then
by full name; no dates, no absolute paths). Python 3 standard library only. Errors (unknown type,
parse error, a name collision, an unwritable output): one line on stderr, exit status 1.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dsdl_signature as dsdl  # noqa: E402  (the parser)
from dsdl_signature import DsdlError  # noqa: E402

PROG = "dsdl_codegen"

CXX_KEYWORDS = frozenset("""
alignas alignof and and_eq asm auto bitand bitor bool break case catch char char8_t char16_t
char32_t class compl concept const consteval constexpr constinit const_cast continue co_await
co_return co_yield decltype default delete do double dynamic_cast else enum explicit export extern
false float for friend goto if inline int long mutable namespace new noexcept not not_eq nullptr
operator or or_eq private protected public register reinterpret_cast requires return short signed
sizeof static static_assert static_cast struct switch template this thread_local throw true try
typedef typeid typename union unsigned using virtual void volatile wchar_t while xor xor_eq
""".split())

# The parameter of the payload-list macro (a type of that name would be replaced in it).
MACRO_PARAMETER = "FSMC_X_"

# Names of the codec runtime (codec.hpp, dsdl.hpp) the generated code uses inside its structs.
RUNTIME_NAMES = frozenset(["BitWriter", "BitReader", "BoundedArray", "Cast", "Error", "Kind",
                           "assignText", "std", MACRO_PARAMETER])

# Members every generated struct may have.
FIXED_MEMBERS = ("kFullName", "kKind", "kDataTypeId", "kSignature", "kCrcSeed", "kMaxBits", "kMaxBytes",
                 "encodeFields", "decodeFields")
UNION_MEMBERS = ("Tag", "tag", "kFields", "kTagBits")

# The locals of the generated functions; renamed (trailing underscore) where a member has the name.
LOCALS = ("w", "r", "v", "Tao", "e", "i", "n", "a", "b", "x", "text", "raw")


# ---------------------------------------------------------------------------------------------
# Names


def camel(snake):
    """'dynamic_node_id' -> 'DynamicNodeId', 'HEALTH_OK' -> 'HealthOk', 'RawIMU' -> 'RawIMU'."""
    words = [w for w in snake.split("_") if w]
    if snake.isupper() or snake.islower() or "_" in snake:
        return "".join(w[:1].upper() + w[1:].lower() for w in words)
    return snake[:1].upper() + snake[1:]


def type_cxx_name(full_name):
    namespaces = full_name.split(".")[:-1]
    short = full_name.split(".")[-1]
    if len(namespaces) == 1 or namespaces == ["uavcan", "protocol"]:
        return short
    return camel(namespaces[-1]) + short


def constant_cxx_name(name):
    return "k" + camel(name)


def field_cxx_name(name):
    return name + "_" if name in CXX_KEYWORDS else name


def crc16_seed(signature):
    """CRC-16-CCITT-FALSE (initial 0xFFFF, polynomial 0x1021, not reflected, no final XOR) of the
    signature's 8 bytes, least significant first."""
    crc = 0xFFFF
    for byte in signature.to_bytes(8, "little"):
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


# ---------------------------------------------------------------------------------------------
# Layout facts the codec depends on


def tao_eligible(field):
    """A dynamic array whose items are at least 8 bits long (the first condition of the tail array
    optimisation; the second is its position)."""
    return field.array is not None and field.array[0] == "dynamic" and field.type.min_bits() >= 8


def tao_fields(part):
    """The fields of a part that the Tao flag reaches: the last of a structure, every field of a
    union (the one held is the last thing encoded)."""
    if not part.fields:
        return []
    return list(part.fields) if part.union else [part.fields[-1]]


def item_tao_sensitive(ftype):
    return isinstance(ftype, dsdl.CompoundType) and part_tao_sensitive(ftype.parts[0])


def field_tao_sensitive(field):
    """True when the field's encoding depends on Tao (given the field is in a position Tao reaches)."""
    if tao_eligible(field):
        return True
    return item_tao_sensitive(field.type)


def part_tao_sensitive(part):
    return any(field_tao_sensitive(f) for f in tao_fields(part))


def part_can_fail(part):
    """True when encoding or decoding can refuse (a length above its maximum, a bad union tag)."""
    if part.union:
        return True
    for f in part.fields:
        if f.array is not None and f.array[0] == "dynamic":
            return True
        if isinstance(f.type, dsdl.CompoundType) and part_can_fail(f.type.parts[0]):
            return True
    return False


def out_of_line(part):
    """A union's codec is a switch over every field; GCC would copy it whole into each place that
    nests the union (param.Value: three in GetSet), so it is kept out of line, once."""
    return "[[gnu::noinline]] " if part.union else ""


def fixed_length(ftype):
    return ftype.min_bits() == ftype.max_bits()


# ---------------------------------------------------------------------------------------------
# The generator


def uint_type(bits):
    for k in (8, 16, 32, 64):
        if bits <= k:
            return "std::uint%d_t" % k
    raise AssertionError(bits)


def int_type(bits):
    for k in (8, 16, 32, 64):
        if bits <= k:
            return "std::int%d_t" % k
    raise AssertionError(bits)


def primitive_cxx(p):
    if p.kind == "bool":
        return "bool"
    if p.kind == "uint":
        return uint_type(p.bits)
    if p.kind == "int":
        return int_type(p.bits)
    return "double" if p.bits == 64 else "float"


def primitive_zero(p):
    if p.kind == "bool":
        return "false"
    if p.kind == "float":
        return "0.0" if p.bits == 64 else "0.0f"
    return "0"


def dsdl_decl(field):
    """The field as the DSDL declares it (normalised), for the comments."""
    return field.normalized()


def doc_text(text):
    """A comment line made safe for a // comment: no line splice at its end."""
    text = text.rstrip()
    while text.endswith("\\"):
        text = text[:-1].rstrip()
    return text


class Generator:
    def __init__(self, registry, listed, source="the command line"):
        self.registry = registry
        self.source = source            # where the list came from, for the header's first line
        self.listed = listed            # CompoundType, in the list's order
        self.names = {}                 # full name -> C++ name
        self.order = []                 # every type to write, dependencies first
        self._collect()

    # -- which types, in which order, under which names --

    def _collect(self):
        seen = set()

        def visit(t):
            if t.full_name in seen:
                return
            seen.add(t.full_name)
            nested = []
            for part in t.parts:
                for f in part.fields:
                    c = f.compound()
                    if c is not None and c.full_name not in [n.full_name for n in nested]:
                        nested.append(c)
            for c in sorted(nested, key=lambda n: n.full_name):
                visit(c)
            self.order.append(t)

        for t in sorted(self.listed, key=lambda n: n.full_name):
            visit(t)
        by_cxx = {}
        for t in self.order:
            name = type_cxx_name(t.full_name)
            if name in by_cxx:
                raise DsdlError("types %s and %s would both be the C++ struct %s"
                                % (by_cxx[name], t.full_name, name))
            if name in RUNTIME_NAMES or name in ("Request", "Response"):
                raise DsdlError("type %s: its C++ name %s is taken by the codec runtime" % (t.full_name, name))
            by_cxx[name] = t.full_name
            self.names[t.full_name] = name

    # -- C++ spelling of fields --

    def scalar_cxx(self, ftype):
        if isinstance(ftype, dsdl.Primitive):
            return primitive_cxx(ftype)
        return self.names[ftype.full_name]

    def field_cxx(self, f):
        item = self.scalar_cxx(f.type)
        if f.array is None:
            return item
        if f.array[0] == "static":
            return "std::array<%s, %d>" % (item, f.array[1])
        return "BoundedArray<%s, %d>" % (item, f.array[1])

    def field_init(self, f):
        if f.array is None and isinstance(f.type, dsdl.Primitive):
            return " = " + primitive_zero(f.type)
        return "{}"

    # -- member names of one struct --

    def members(self, t, part, sname):
        """name -> what, for every member of the struct of `part`; refuses collisions."""
        taken = {}

        def claim(name, what):
            if name in taken:
                raise DsdlError("%s: %s and %s would both be the C++ member %s::%s"
                                % (t.full_name, taken[name], what, sname, name))
            if name == sname or name in self.names.values() or name in RUNTIME_NAMES:
                raise DsdlError("%s: %s would be the C++ member %s, the name of a type"
                                % (t.full_name, what, name))
            taken[name] = what

        for m in FIXED_MEMBERS:
            claim(m, "the generated member %s" % m)
        if part.union:
            for m in UNION_MEMBERS:
                claim(m, "the generated member %s" % m)
        for c in part.constants:
            claim(constant_cxx_name(c.name), "constant %s" % c.name)
        for f in part.fields:
            if f.is_void():
                continue
            claim(field_cxx_name(f.name), "field %s" % f.name)
            if f.array is not None and f.array[0] == "dynamic":
                claim("kMax" + camel(f.name), "the capacity of field %s" % f.name)
            if part.union:
                claim("make" + camel(f.name), "the maker of field %s" % f.name)
        return taken

    @staticmethod
    def local_names(members):
        out = {}
        for name in LOCALS:
            n = name
            while n in members:
                n += "_"
            out[name] = n
        return out

    # -- output --

    def generate(self, display):
        out = []
        listed = [t.full_name for t in self.listed]
        roots = sorted(set(display(r) for r in self.registry.roots))
        out.append("// GENERATED by tools/dsdl_codegen.py from the DSDL definitions in %s (the types of %s"
                   % (", ".join(r + "/" for r in roots), self.source))
        out.append("// and the types they nest); do not edit. Change a .uavcan file or the list and rebuild.")
        out.append("//")
        out.append("// Every struct is a DSDL type (its file is named above it) with its data type ID, data type")
        out.append("// signature, CRC-16 seed and maximum length, its constants and fields, and its codec:")
        out.append("// encodeFields/decodeFields over dsdl.hpp's bit writer and reader, with the specification's")
        out.append("// cast modes, float16 rounding, length prefixes, union tags and tail array optimisation")
        out.append("// (template flag Tao: true at the top level). Run them on a payload with encode/decode (codec.hpp).")
        out.append("// The rules, the naming and the list: tools/dsdl_codegen.py, dsdl/README.md.")
        out.append("//")
        out.append("// Firmware rules: header-only, constexpr, noexcept, no heap, no exceptions, no RTTI.")
        out.append("#pragma once")
        out.append("")
        out.append('#include "fsmc/dronecan/codec.hpp"')
        out.append('#include "fsmc/dronecan/dsdl.hpp"')
        out.append("")
        out.append("#include <array>")
        out.append("#include <cstddef>")
        out.append("#include <cstdint>")
        out.append("#include <string_view>")
        out.append("")
        out.append("namespace fsmc::dronecan {")
        for t in self.order:
            out.append("")
            out.extend(self.type_lines(t, display))
        out.append("")
        out.append("}  // namespace fsmc::dronecan")
        out.append("")
        out.append("/// The payload types of the list's %d types (a message, or a service's Request and Response),"
                   % len(listed))
        out.append("/// in the list's order: %s(T) for each." % MACRO_PARAMETER)
        payloads = []
        for t in self.listed:
            name = self.names[t.full_name]
            if t.kind == "service":
                payloads += ["fsmc::dronecan::%s::Request" % name, "fsmc::dronecan::%s::Response" % name]
            else:
                payloads.append("fsmc::dronecan::%s" % name)
        out.append("#define FSMC_DRONECAN_PAYLOAD_TYPES(%s) \\" % MACRO_PARAMETER)
        for i, p in enumerate(payloads):
            out.append("    %s(%s)%s" % (MACRO_PARAMETER, p, " \\" if i + 1 < len(payloads) else ""))
        out.append("")
        return "\n".join(out)

    def type_lines(self, t, display):
        name = self.names[t.full_name]
        where = display(t.path)
        if t.default_id is not None:
            what = "%s %d" % (t.kind, t.default_id)
        else:
            what = "%s, no default ID" % t.kind
        lines = ["/// %s: %s (%s)." % (t.full_name, what, where)]
        if t.doc:
            lines.append("///")
            lines += [("/// " + doc_text(d)).rstrip() for d in t.doc]
        header = ["static constexpr std::string_view kFullName = \"%s\";" % t.full_name,
                  "static constexpr Kind kKind = Kind::%s;" % ("Service" if t.kind == "service" else "Message")]
        if t.default_id is not None:
            header.append("static constexpr std::uint16_t kDataTypeId = %d;" % t.default_id)
        header.append("static constexpr std::uint64_t kSignature = 0x%016XULL;  ///< data type signature" % t.signature)
        header.append("static constexpr std::uint16_t kCrcSeed = 0x%04X;  ///< CRC-16 of the signature: the transfer CRC's start"
                      % crc16_seed(t.signature))
        if t.kind == "message":
            lines.append("struct %s {" % name)
            lines += ["    " + h for h in header]
            lines += self.part_lines(t, t.parts[0], name, "    ")
            lines.append("};")
            return lines
        lines.append("struct %s {" % name)
        lines += ["    " + h for h in header]
        for part, pname in zip(t.parts, ("Request", "Response")):
            lines.append("")
            lines.append("    /// The %s of %s." % (pname.lower(), t.full_name))
            lines.append("    struct %s {" % pname)
            lines += self.part_lines(t, part, pname, "        ")
            lines.append("    };")
        lines.append("};")
        return lines

    def part_lines(self, t, part, sname, ind):
        members = self.members(t, part, sname)
        loc = self.local_names(members)
        lines = []
        lines.append(ind + "static constexpr std::size_t kMaxBits = %d;  ///< every length prefix counted" % part.max_bits())
        lines.append(ind + "static constexpr std::size_t kMaxBytes = %d;" % ((part.max_bits() + 7) // 8))
        if part.constants:
            lines.append("")
            for c in part.constants:
                lines += [ind + ("/// " + doc_text(d)).rstrip() for d in c.comments]
                note = "%s %s = %s" % (c.type.name(), c.name, c.init)
                if c.trailing:
                    note += ": " + doc_text(c.trailing)
                lines.append(ind + "static constexpr %s %s = %s;  ///< %s"
                             % (primitive_cxx(c.type), constant_cxx_name(c.name), self.constant_value(c), note))
        capacities = [f for f in part.fields if f.array is not None and f.array[0] == "dynamic"]
        if capacities:
            lines.append("")
            for f in capacities:
                lines.append(ind + "static constexpr std::size_t kMax%s = %d;" % (camel(f.name), f.array[1]))
        if part.union:
            lines.append("")
            enumerators = ", ".join("%s = %d" % (camel(f.name), i) for i, f in enumerate(part.fields))
            lines.append(ind + "enum class Tag : std::uint8_t { %s };" % enumerators)
            lines.append(ind + "static constexpr std::size_t kFields = %d;" % len(part.fields))
            lines.append(ind + "static constexpr unsigned kTagBits = %d;" % part.tag_bits())
        lines.append("")
        if part.union:
            lines.append(ind + "Tag tag = Tag::%s;  ///< the field held: only it is encoded" % camel(part.fields[0].name))
        for f in part.fields:
            lines += [ind + ("/// " + doc_text(d)).rstrip() for d in f.comments]
            if f.is_void():
                lines.append(ind + "// %s (padding: written as zeros, skipped when read)" % f.type.name())
                continue
            note = dsdl_decl(f)
            if f.trailing:
                note += ": " + doc_text(f.trailing)
            lines.append(ind + "%s %s%s;  ///< %s" % (self.field_cxx(f), field_cxx_name(f.name), self.field_init(f), note))
        if part.union:
            lines += self.union_helpers(part, sname, ind, loc)
        else:
            lines.append("")
            lines.append(ind + "friend constexpr bool operator==(const %s&, const %s&) noexcept = default;" % (sname, sname))
        lines.append("")
        lines += self.encode_lines(part, sname, ind, loc)
        lines.append("")
        lines += self.decode_lines(part, sname, ind, loc)
        return lines

    def constant_value(self, c):
        p = c.type
        if p.kind == "bool":
            return "true" if c.value else "false"
        if p.kind == "float":
            text = c.init
            if not (dsdl.FLOAT_RE.match(text) and any(ch in text for ch in ".eE")):
                text = repr(float(c.value))
            return text if p.bits == 64 else text + "f"
        v = c.value
        if p.kind == "int" and p.bits > 32 and v == -(1 << 63):
            return "(-0x7FFFFFFFFFFFFFFFLL - 1)"
        hexa = c.init.lstrip("+-").startswith("0x")
        body = ("0x%X" % abs(v)) if hexa else str(abs(v))
        suffix = ("ULL" if p.kind == "uint" else "LL") if p.bits > 32 else ""
        return ("-" if v < 0 else "") + body + suffix

    def union_helpers(self, part, sname, ind, loc):
        x, v, text, a, b = loc["x"], loc["v"], loc["text"], loc["a"], loc["b"]
        lines = [""]
        for f in part.fields:
            fname = field_cxx_name(f.name)
            ctype = self.field_cxx(f)
            by_value = f.array is None and isinstance(f.type, dsdl.Primitive)
            param = "%s %s" % (ctype, x) if by_value else "const %s& %s" % (ctype, x)
            if isinstance(f.type, dsdl.CompoundType) and f.array is None:
                param += " = {}"
            lines.append(ind + "[[nodiscard]] static constexpr %s make%s(%s) noexcept {" % (sname, camel(f.name), param))
            lines.append(ind + "    %s %s;" % (sname, v))
            lines.append(ind + "    %s.tag = Tag::%s;" % (v, camel(f.name)))
            lines.append(ind + "    %s.%s = %s;" % (v, fname, x))
            lines.append(ind + "    return %s;" % v)
            lines.append(ind + "}")
            if (f.array is not None and f.array[0] == "dynamic" and isinstance(f.type, dsdl.Primitive)
                    and f.type.kind == "uint" and f.type.bits == 8):
                lines.append(ind + "/// Text: an over-long `%s` gives an empty %s (check its size)." % (text, fname))
                lines.append(ind + "[[nodiscard]] static constexpr %s make%s(std::string_view %s) noexcept {"
                             % (sname, camel(f.name), text))
                lines.append(ind + "    %s %s;" % (sname, v))
                lines.append(ind + "    %s.tag = Tag::%s;" % (v, camel(f.name)))
                lines.append(ind + "    (void)assignText(%s.%s, %s);" % (v, fname, text))
                lines.append(ind + "    return %s;" % v)
                lines.append(ind + "}")
        lines.append("")
        lines.append(ind + "/// Equal: the same tag and the same value in the field it names.")
        lines.append(ind + "friend constexpr bool operator==(const %s& %s, const %s& %s) noexcept {" % (sname, a, sname, b))
        lines.append(ind + "    if (%s.tag != %s.tag) {" % (a, b))
        lines.append(ind + "        return false;")
        lines.append(ind + "    }")
        lines.append(ind + "    switch (%s.tag) {" % a)
        for f in part.fields:
            fname = field_cxx_name(f.name)
            lines.append(ind + "        case Tag::%s: return %s.%s == %s.%s;" % (camel(f.name), a, fname, b, fname))
        lines.append(ind + "    }")
        lines.append(ind + "    return false;")
        lines.append(ind + "}")
        return lines

    @staticmethod
    def union_case(f, statements, ind):
        """A union's case: on one line when it is one statement, else in braces."""
        label = "case Tag::%s:" % camel(f.name)
        if len(statements) == 1:
            return [ind + "%s %s break;" % (label, statements[0].strip())]
        return [ind + label + " {"] + statements + [ind + "    break;", ind + "}"]

    # -- encode --
    #
    # `Tao` is each codec's template parameter: true for the top level (codec.hpp's encode/decode),
    # passed on to where the optimisation reaches, false elsewhere. A field's `tao` argument below
    # is "false", Tao, or (for the last item of an array) a condition on the index.

    def nested_call(self, ftype, fn, args, tao_arg):
        """The call of a nested type's codec; a condition picks the Tao or the false instance."""
        name = self.names[ftype.full_name]
        if tao_arg in ("false", "true") or tao_arg == self.tao_name:
            return "%s::%s<%s>(%s)" % (name, fn, tao_arg, args)
        return "(%s) ? %s::%s<%s>(%s) : %s::%s<false>(%s)" % (tao_arg, name, fn, self.tao_name, args, name, fn, args)

    def write_item(self, ftype, cast, expr, tao_arg, ind, loc):
        """Statements that write one scalar item."""
        w, e = loc["w"], loc["e"]
        if isinstance(ftype, dsdl.CompoundType):
            call = self.nested_call(ftype, "encodeFields", "%s, %s" % (w, expr), tao_arg)
            if part_can_fail(ftype.parts[0]):
                return [ind + "if (const Error %s = %s; %s != Error::None) {" % (e, call, e),
                        ind + "    return %s;" % e,
                        ind + "}"]
            return [ind + "(void)" + call + ";" if call.startswith("(") else ind + call + ";"]
        cast_arg = ", Cast::Truncated" if cast == "truncated" else ""
        k = ftype.kind
        if k == "bool":
            return [ind + "%s.writeBool(%s);" % (w, expr)]
        if k == "uint":
            return [ind + "%s.writeUnsigned(%s, %d%s);" % (w, expr, ftype.bits, cast_arg)]
        if k == "int":
            return [ind + "%s.writeSigned(%s, %d%s);" % (w, expr, ftype.bits, cast_arg)]
        if ftype.bits == 16:
            return [ind + "%s.writeFloat16(%s%s);" % (w, expr, cast_arg)]
        if ftype.bits == 32:
            return [ind + "%s.writeFloat32(%s);" % (w, expr)]
        return [ind + "%s.writeFloat64(%s);" % (w, expr)]

    def write_field(self, f, tao_here, expr, ind, loc):
        """Statements that write field `f` (`expr` is the member); `tao_here`: the field is in a
        position the Tao flag reaches."""
        w, i, x, tao = loc["w"], loc["i"], loc["x"], self.tao_name
        if f.is_void():
            return [ind + "%s.writeVoid(%d);" % (w, f.type.bits)]
        if f.array is None:
            return self.write_item(f.type, f.cast, expr, tao if tao_here and item_tao_sensitive(f.type) else "false", ind, loc)
        item_tao = tao_here and item_tao_sensitive(f.type)
        lines = []
        if f.array[0] == "static":
            n = f.array[1]
            if item_tao:
                lines.append(ind + "for (std::size_t %s = 0; %s < %d; ++%s) {" % (i, i, n, i))
                lines += self.write_item(f.type, f.cast, "%s[%s]" % (expr, i), "%s + 1 == %d" % (i, n), ind + "    ", loc)
            else:
                ref = "const %s" % self.scalar_cxx(f.type) + ("&" if isinstance(f.type, dsdl.CompoundType) else "")
                lines.append(ind + "for (%s %s : %s) {" % (ref, x, expr))
                lines += self.write_item(f.type, f.cast, x, "false", ind + "    ", loc)
            lines.append(ind + "}")
            return lines
        prefix_bits = f.array[1].bit_length()
        lines.append(ind + "if (%s.size > kMax%s) {" % (expr, camel(f.name)))
        lines.append(ind + "    return Error::ArrayTooLong;")
        lines.append(ind + "}")
        optimised = tao_here and tao_eligible(f)
        if optimised:
            lines.append(ind + "if constexpr (!%s) {  // tail array optimisation: no length at the top level" % tao)
            lines.append(ind + "    %s.writeUnsigned(%s.size, %d);" % (w, expr, prefix_bits))
            lines.append(ind + "}")
        else:
            lines.append(ind + "%s.writeUnsigned(%s.size, %d);" % (w, expr, prefix_bits))
        lines.append(ind + "for (std::size_t %s = 0; %s < %s.size; ++%s) {" % (i, i, expr, i))
        last = "%s + 1 == %s.size" % (i, expr) if (item_tao and not optimised) else "false"
        lines += self.write_item(f.type, f.cast, "%s.items[%s]" % (expr, i), last, ind + "    ", loc)
        lines.append(ind + "}")
        return lines

    def codec_head(self, part, ind, what, signature):
        """The template head and the declaration of encodeFields/decodeFields."""
        return [ind + "/// %s (%s: the top level; codec.hpp's %s calls this with true)." % (what[0], self.tao_name, what[1]),
                ind + "template <bool %s>" % self.tao_name,
                ind + "%sstatic constexpr Error %s noexcept {" % (out_of_line(part), signature)]

    def encode_lines(self, part, sname, ind, loc):
        w, v = loc["w"], loc["v"]
        self.tao_name = loc["Tao"]
        uses_tao = part_tao_sensitive(part)
        what = ("The fields into `%s`" % w, "encode")
        if not part.fields:
            return self.codec_head(part, ind, what, "encodeFields(BitWriter&, const %s&)" % sname) + \
                [ind + "    return Error::None;", ind + "}"]
        lines = self.codec_head(part, ind, what, "encodeFields(BitWriter& %s, const %s& %s)" % (w, sname, v))
        body = ind + "    "
        tao_set = tao_fields(part)
        if part.union:
            lines.append(body + "if (static_cast<std::size_t>(%s.tag) >= kFields) {" % v)
            lines.append(body + "    return Error::BadUnionTag;")
            lines.append(body + "}")
            lines.append(body + "%s.writeUnsigned(static_cast<std::uint8_t>(%s.tag), kTagBits);" % (w, v))
            lines.append(body + "switch (%s.tag) {" % v)
            for f in part.fields:
                lines += self.union_case(f, self.write_field(f, uses_tao, "%s.%s" % (v, field_cxx_name(f.name)),
                                                             body + "        ", loc), body + "    ")
            lines.append(body + "}")
        else:
            for f in part.fields:
                expr = "%s.%s" % (v, field_cxx_name(f.name)) if not f.is_void() else None
                lines += self.write_field(f, uses_tao and f in tao_set, expr, body, loc)
        lines.append(body + "return Error::None;")
        lines.append(ind + "}")
        return lines

    # -- decode --

    def read_item(self, ftype, target, tao_arg, ind, loc):
        r, e = loc["r"], loc["e"]
        if isinstance(ftype, dsdl.CompoundType):
            call = self.nested_call(ftype, "decodeFields", "%s, %s" % (r, target), tao_arg)
            if part_can_fail(ftype.parts[0]):
                return [ind + "if (const Error %s = %s; %s != Error::None) {" % (e, call, e),
                        ind + "    return %s;" % e,
                        ind + "}"]
            return [ind + "(void)" + call + ";" if call.startswith("(") else ind + call + ";"]
        k = ftype.kind
        if k == "bool":
            value = "%s.readBool()" % r
        elif k == "uint":
            value = "%s.readUnsigned(%d)" % (r, ftype.bits)
            if uint_type(ftype.bits) != "std::uint64_t":
                value = "static_cast<%s>(%s)" % (uint_type(ftype.bits), value)
        elif k == "int":
            value = "%s.readSigned(%d)" % (r, ftype.bits)
            if int_type(ftype.bits) != "std::int64_t":
                value = "static_cast<%s>(%s)" % (int_type(ftype.bits), value)
        else:
            value = "%s.readFloat%d()" % (r, ftype.bits)
        return [ind + "%s = %s;" % (target, value)]

    def read_field(self, f, tao_here, expr, ind, loc):
        r, i, x, n, tao = loc["r"], loc["i"], loc["x"], loc["n"], self.tao_name
        if f.is_void():
            return [ind + "%s.skip(%d);" % (r, f.type.bits)]
        if f.array is None:
            return self.read_item(f.type, expr, tao if tao_here and item_tao_sensitive(f.type) else "false", ind, loc)
        item_tao = tao_here and item_tao_sensitive(f.type)
        lines = []
        if f.array[0] == "static":
            size = f.array[1]
            if item_tao:
                lines.append(ind + "for (std::size_t %s = 0; %s < %d; ++%s) {" % (i, i, size, i))
                lines += self.read_item(f.type, "%s[%s]" % (expr, i), "%s + 1 == %d" % (i, size), ind + "    ", loc)
            else:
                lines.append(ind + "for (%s& %s : %s) {" % (self.scalar_cxx(f.type), x, expr))
                lines += self.read_item(f.type, x, "false", ind + "    ", loc)
            lines.append(ind + "}")
            return lines
        cap = "kMax" + camel(f.name)
        prefix = "static_cast<std::size_t>(%s.readUnsigned(%d))" % (r, f.array[1].bit_length())
        optimised = tao_here and tao_eligible(f)
        if optimised and not fixed_length(f.type):
            # Items of variable length: take items while an item's minimum length remains.
            lines.append(ind + "if constexpr (%s) {  // tail array optimisation: items while an item's minimum length remains"
                         % tao)
            lines.append(ind + "    %s.size = 0;" % expr)
            lines.append(ind + "    while (%s.remainingBits() >= %d) {" % (r, f.type.min_bits()))
            lines.append(ind + "        if (%s.size == %s) {" % (expr, cap))
            lines.append(ind + "            return Error::ArrayTooLong;")
            lines.append(ind + "        }")
            lines += self.read_item(f.type, "%s.items[%s.size]" % (expr, expr), "false", ind + "        ", loc)
            lines.append(ind + "        ++%s.size;" % expr)
            lines.append(ind + "    }")
            lines.append(ind + "    return Error::None;")
            lines.append(ind + "}")
            # (the code below is then the non-optimised case; the compiler drops it when Tao is true)
        # The length in a local (the reader's position is a size_t too: the compiler could not keep
        # the member in a register across the reads).
        if optimised and fixed_length(f.type):
            lines.append(ind + "{  // tail array optimisation at the top level: every whole item that remains")
            lines.append(ind + "    const std::size_t %s = %s ? %s.remainingBits() / %d : %s;"
                         % (n, tao, r, f.type.min_bits(), prefix))
        else:
            lines.append(ind + "{")
            lines.append(ind + "    const auto %s = %s;" % (n, prefix))
        lines.append(ind + "    if (%s > %s) {" % (n, cap))
        lines.append(ind + "        return Error::ArrayTooLong;")
        lines.append(ind + "    }")
        lines.append(ind + "    %s.size = %s;" % (expr, n))
        lines.append(ind + "    for (std::size_t %s = 0; %s < %s; ++%s) {" % (i, i, n, i))
        last = "%s + 1 == %s" % (i, n) if (item_tao and not optimised) else "false"
        lines += self.read_item(f.type, "%s.items[%s]" % (expr, i), last, ind + "        ", loc)
        lines.append(ind + "    }")
        lines.append(ind + "}")
        return lines

    def decode_lines(self, part, sname, ind, loc):
        r, v, raw = loc["r"], loc["v"], loc["raw"]
        self.tao_name = loc["Tao"]
        uses_tao = part_tao_sensitive(part)
        what = ("The fields from `%s`" % r, "decode")
        if not part.fields:
            return self.codec_head(part, ind, what, "decodeFields(BitReader&, %s&)" % sname) + \
                [ind + "    return Error::None;", ind + "}"]
        lines = self.codec_head(part, ind, what, "decodeFields(BitReader& %s, %s& %s)" % (r, sname, v))
        body = ind + "    "
        tao_set = tao_fields(part)
        if part.union:
            lines.append(body + "const auto %s = static_cast<std::size_t>(%s.readUnsigned(kTagBits));" % (raw, r))
            lines.append(body + "if (%s >= kFields) {" % raw)
            lines.append(body + "    return Error::BadUnionTag;")
            lines.append(body + "}")
            lines.append(body + "%s = %s{};" % (v, sname))
            lines.append(body + "%s.tag = static_cast<Tag>(%s);" % (v, raw))
            lines.append(body + "switch (%s.tag) {" % v)
            for f in part.fields:
                lines += self.union_case(f, self.read_field(f, uses_tao, "%s.%s" % (v, field_cxx_name(f.name)),
                                                            body + "        ", loc), body + "    ")
            lines.append(body + "}")
        else:
            for f in part.fields:
                expr = "%s.%s" % (v, field_cxx_name(f.name)) if not f.is_void() else None
                lines += self.read_field(f, uses_tao and f in tao_set, expr, body, loc)
        lines.append(body + "return Error::None;")
        lines.append(ind + "}")
        return lines


# ---------------------------------------------------------------------------------------------
# The command line


def read_list(path):
    """The type list: one full name a line, '#' comments and blank lines ignored."""
    names = []
    for lineno, raw in enumerate(dsdl.read_text(path).splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if len(line.split()) != 1:
            raise DsdlError("%s:%d: want one full type name a line, e.g. uavcan.protocol.NodeStatus" % (path, lineno))
        if line in names:
            raise DsdlError("%s:%d: %s listed twice" % (path, lineno, line))
        names.append(line)
    if not names:
        raise DsdlError("%s: lists no type" % path)
    return names


def make_display(roots):
    """Paths as the generated comments show them: relative to the roots' parent directory."""
    base = os.path.dirname(os.path.abspath(roots[0]))

    def display(path):
        rel = os.path.relpath(os.path.abspath(path), base)
        return rel.replace(os.sep, "/") if not rel.startswith("..") else os.path.basename(path)
    return display


def write_output(path, text):
    if path == "-":
        sys.stdout.write(text)
        return
    directory = os.path.dirname(os.path.abspath(path))
    tmp = path + ".tmp"
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            if fh.read() == text:
                return  # unchanged: keep its time stamp, so nothing that includes it rebuilds
    except OSError:
        pass
    try:
        os.makedirs(directory, exist_ok=True)
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as e:
        raise DsdlError("cannot write %s: %s" % (path, e.strerror))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="dsdl_codegen.py",
                                 description="C++ structs and codecs from DroneCAN (UAVCAN v0) DSDL definitions.")
    ap.add_argument("--root", action="append", metavar="DIR",
                    help="directory holding root namespaces (repeatable; default: the repo's dsdl/)")
    ap.add_argument("--list", metavar="FILE", help="the types to generate, one full name a line")
    ap.add_argument("types", nargs="*", metavar="TYPE", help="more full type names")
    ap.add_argument("--out", metavar="FILE", help="the header to write ('-': standard output)")
    ap.add_argument("--names", action="store_true", help="print each generated type's C++ name instead")
    args = ap.parse_args(argv)
    if not (args.list or args.types):
        ap.error("give --list FILE or TYPE...")
    if not (args.out or args.names):
        ap.error("give --out FILE (or --names)")
    try:
        roots = args.root or [dsdl.default_root()]
        for r in roots:
            if not os.path.isdir(r):
                raise DsdlError("root directory %s not found" % r)
        names = read_list(args.list) if args.list else []
        for n in args.types:
            if n in names:
                raise DsdlError("%s named twice" % n)
            names.append(n)
        registry = dsdl.Registry(roots)
        listed = [registry.get(n) for n in names]
        display = make_display(roots)
        gen = Generator(registry, listed, display(args.list) if args.list else "the command line")
        if args.names:
            for t in gen.order:
                print("%s %s" % (t.full_name, gen.names[t.full_name]))
            return 0
        write_output(args.out, gen.generate(display))
    except DsdlError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
