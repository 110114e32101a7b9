#!/usr/bin/env python3
"""Data type signatures of DroneCAN (UAVCAN v0) DSDL definitions, by the specification's rules.

    tools/dsdl_signature.py --root dsdl fsmc.AttitudeTarget     -> fsmc.AttitudeTarget 20720 0x...
    tools/dsdl_signature.py --root dsdl --all                   every type under the root(s)
    tools/dsdl_signature.py --root dsdl --check TABLE           compare with a table, exit 1 on a difference
    tools/dsdl_signature.py --self-test                         CRC-64-WE check value, the spec's normalisation examples
    tools/dsdl_signature.py --root dsdl --check-ids dsdl/public_ids.txt
                                                                no default ID of ours taken by a public type
    tools/dsdl_signature.py --list-ids --root DIR               NAME KIND ID of every fixed-ID file under DIR

Options: --normalized (print the normalised definition of each type too), --sizes (append the
maximum payload in bytes: "N" for a message, "REQ/RESP" for a service).

Rules followed (DroneCAN specification, "Data structure description language", "Signature"):
  - Signature hash: CRC-64-WE, polynomial 0x42F0E1EBA9EA3693, initial value 0xFFFFFFFFFFFFFFFF,
    not reflected, output XOR 0xFFFFFFFFFFFFFFFF, check value 0x62EC59E3F1A4F00A for "123456789".
  - Normalised definition: comments removed; constants removed; every primitive field gets its cast
    mode written out (default "saturated"; nested types and voids take none); "[<X]" becomes
    "[<=X-1]"; short nested type names become full names; whitespace normalised (no empty lines,
    no leading/trailing whitespace, one space between tokens); directives (@union) and the service
    response marker "---" kept; the full data type name prepended as the first line; lines joined
    with "\\n" (no final newline).
  - DSDL signature = hash of the normalised definition (ASCII).
  - Data type signature: start from the DSDL signature; for each field of a nested compound type
    (also as an array element), top to bottom (request, then response), extend the hash with the
    nested type's data type signature: feed the nested signature (8 bytes, LSB first), then the
    hash value saved before that (8 bytes, LSB first).
  - Maximum payload (--sizes): the largest encoded length in bits rounded up to bytes, with every
    dynamic array's length prefix counted (the generated codecs' kMaxBytes).

tools/dsdl_codegen.py generates the C++ structs and codecs from the types this parser reads.

A type "a.b.C" is the file a/b/C.uavcan or a/b/<ID>.C.uavcan under a root directory, whose
subdirectories are the root namespaces (e.g. dsdl/uavcan, dsdl/fsmc). Python 3 standard library only.
Errors (unknown type, missing file, parse error, mismatch): one line on stderr, exit status 1.
"""
import argparse
import os
import re
import sys
import tempfile

MASK64 = 0xFFFFFFFFFFFFFFFF
POLY = 0x42F0E1EBA9EA3693
CHECK_VALUE = 0x62EC59E3F1A4F00A  # CRC-64/WE of b"123456789" (reveng catalogue)

PROG = "dsdl_signature"


class DsdlError(Exception):
    """An error in a definition or a lookup; str() is the one line reported."""


# ---------------------------------------------------------------------------------------------
# CRC-64-WE and the signature extension


class Crc64We:
    """CRC-64-WE; Crc64We(start=s) continues the hash whose value is s (undoes the output XOR)."""

    def __init__(self, start=None):
        self._reg = MASK64 if start is None else ((start & MASK64) ^ MASK64)

    def add(self, data):
        reg = self._reg
        for byte in data:
            reg ^= (byte & 0xFF) << 56
            for _ in range(8):
                if reg & (1 << 63):
                    reg = ((reg << 1) & MASK64) ^ POLY
                else:
                    reg = (reg << 1) & MASK64
        self._reg = reg
        return self

    def value(self):
        return self._reg ^ MASK64


def crc64we(data):
    return Crc64We().add(data).value()


def le64(value):
    return (value & MASK64).to_bytes(8, "little")


def extend_signature(current, nested):
    """The specification's hash extension: continue from `current`, feed `nested` LSB first, then
    the saved `current` LSB first."""
    return Crc64We(start=current).add(le64(nested)).add(le64(current)).value()


# ---------------------------------------------------------------------------------------------
# Types

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
FILE_RE = re.compile(r"^(?:([0-9]+)\.)?([^.]+)\.uavcan$")
TYPE_TOKEN_RE = re.compile(r"^([A-Za-z0-9_.]+)(?:\[(<=|<)?([^\]]*)\])?$")
CAST_MODES = ("saturated", "truncated")
MAX_FULL_NAME = 80
MAX_MESSAGE_ID = 65535
MAX_SERVICE_ID = 255


class Primitive:
    def __init__(self, kind, bits):
        self.kind = kind  # "bool", "int", "uint", "float"
        self.bits = bits

    def name(self):
        return "bool" if self.kind == "bool" else "%s%d" % (self.kind, self.bits)

    def max_bits(self):
        return self.bits

    def min_bits(self):
        return self.bits


def parse_primitive(token):
    """Primitive or void type for a token, None if it names none; raises on a bad bit length."""
    if token == "bool":
        return Primitive("bool", 1)
    m = re.match(r"^(u?int|float|void)([0-9]+)$", token)
    if not m:
        return None
    kind, digits = m.group(1), m.group(2)
    if digits.startswith("0"):
        raise DsdlError("bad bit length in type '%s'" % token)
    bits = int(digits)
    if kind == "float":
        if bits not in (16, 32, 64):
            raise DsdlError("no such type '%s' (float16, float32 and float64 only)" % token)
    elif kind == "void":
        if not 1 <= bits <= 64:
            raise DsdlError("no such type '%s' (void1..void64)" % token)
    elif not 2 <= bits <= 64:
        raise DsdlError("no such type '%s' (%s2..%s64)" % (token, kind, kind))
    return Primitive(kind, bits)


class Field:
    """A field: type (Primitive or CompoundType), array None / ("static", n) / ("dynamic", max),
    cast mode (primitives only), name; a void field has kind "void" and no name."""

    def __init__(self, ftype, array, cast, name, line):
        self.type = ftype
        self.array = array
        self.cast = cast
        self.name = name
        self.line = line
        self.comments = []     # the comment lines just above it (no blank line between)
        self.trailing = None   # the comment on its own line

    def is_void(self):
        return isinstance(self.type, Primitive) and self.type.kind == "void"

    def compound(self):
        return self.type if isinstance(self.type, CompoundType) else None

    def normalized(self):
        if self.is_void():
            return self.type.name()
        if self.array is None:
            arr = ""
        elif self.array[0] == "static":
            arr = "[%d]" % self.array[1]
        else:
            arr = "[<=%d]" % self.array[1]
        if isinstance(self.type, Primitive):
            return "%s %s%s %s" % (self.cast, self.type.name(), arr, self.name)
        return "%s%s %s" % (self.type.full_name, arr, self.name)

    def max_bits(self):
        item = self.type.max_bits()
        if self.array is None:
            return item
        if self.array[0] == "static":
            return self.array[1] * item
        return self.array[1].bit_length() + self.array[1] * item

    def min_bits(self):
        """The minimum bit length as the specification counts it for the tail array optimisation:
        a dynamic array counts 0 (its length prefix too: the spec's root.Q, int4 + float64[<=64],
        is 4 bits long at least)."""
        if self.array is None:
            return self.type.min_bits()
        if self.array[0] == "static":
            return self.array[1] * self.type.min_bits()
        return 0


class Constant:
    """A constant: primitive type, name, the initializer as written, its value (int, float or
    bool), and its comments."""

    def __init__(self, ptype, name, init, value, line):
        self.type = ptype
        self.name = name
        self.init = init
        self.value = value
        self.line = line
        self.comments = []
        self.trailing = None


class Part:
    """A message, or the request or response part of a service."""

    def __init__(self):
        self.union = False
        self.fields = []
        self.constants = []
        self.names = set()
        self.attributes = 0

    def tag_bits(self):
        """A union's tag width, ceil(log2(number of fields))."""
        return (len(self.fields) - 1).bit_length()

    def max_bits(self):
        if self.union:
            return self.tag_bits() + max(f.max_bits() for f in self.fields)
        return sum(f.max_bits() for f in self.fields)

    def min_bits(self):
        if self.union:
            return self.tag_bits() + min(f.min_bits() for f in self.fields)
        return sum(f.min_bits() for f in self.fields)


class CompoundType:
    def __init__(self, full_name, default_id, path):
        self.full_name = full_name
        self.namespace = full_name.rsplit(".", 1)[0]
        self.default_id = default_id
        self.path = path
        self.parts = [Part()]
        self.normalized_lines = []
        self.dsdl_signature = None
        self.signature = None
        self.doc = []  # the file's first comment block

    @property
    def kind(self):
        return "service" if len(self.parts) == 2 else "message"

    def max_bits(self):  # as a nested type (only messages nest)
        return self.parts[0].max_bits()

    def min_bits(self):
        return self.parts[0].min_bits()

    def max_payload(self):
        """Bytes, per part (one for a message, request and response for a service)."""
        return [(p.max_bits() + 7) // 8 for p in self.parts]

    def normalized(self):
        return "\n".join([self.full_name] + self.normalized_lines)


# ---------------------------------------------------------------------------------------------
# Literals (constant initializers and array sizes)


def parse_int_literal(text):
    """Integer literal per the specification (0, decimal, 0x, 0b, 0o, optional sign); None if not."""
    m = re.match(r"^([+-]?)(0|[1-9][0-9]*|0x[0-9A-Fa-f]+|0b[01]+|0o[0-7]+)$", text)
    if not m:
        return None
    body = m.group(2)
    if body.startswith("0x"):
        value = int(body[2:], 16)
    elif body.startswith("0b"):
        value = int(body[2:], 2)
    elif body.startswith("0o"):
        value = int(body[2:], 8)
    else:
        value = int(body)
    return -value if m.group(1) == "-" else value


FLOAT_RE = re.compile(r"^[+-]?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][+-]?[0-9]+)?$")
CHAR_RE = re.compile(r"^'(?:[\x20-\x26\x28-\x5B\x5D-\x7E]|\\[nrt0\\']|\\x[0-9A-Fa-f]{2})'$")


def char_value(text):
    body = text[1:-1]
    if body.startswith("\\x"):
        return int(body[2:], 16)
    if body.startswith("\\"):
        return {"n": 10, "r": 13, "t": 9, "0": 0, "\\": 92, "'": 39}[body[1]]
    return ord(body)


FLOAT_LIMITS = {16: 65504.0, 32: 3.4028234663852886e38, 64: sys.float_info.max}


def check_constant(ptype, init):
    """The value of initializer `init` for primitive `ptype`: a bool, an int, or a float for a
    float constant. Raises if it is not a valid initializer or loses data."""
    init = re.sub(r"^([+-])\s+", r"\1", init.strip())  # "- 42" (the spec's example) is -42
    if init in ("true", "false"):
        if ptype.kind != "bool":
            raise DsdlError("boolean initializer for a %s constant" % ptype.name())
        return init == "true"
    if CHAR_RE.match(init):
        value = char_value(init)
    else:
        value = parse_int_literal(init)
        if value is None:
            if not FLOAT_RE.match(init):
                raise DsdlError("bad constant initializer '%s'" % init)
            if ptype.kind != "float":
                raise DsdlError("floating point initializer '%s' for a %s constant" % (init, ptype.name()))
            value_f = float(init)
            if value_f != value_f or abs(value_f) > FLOAT_LIMITS[ptype.bits]:
                raise DsdlError("initializer '%s' overflows %s" % (init, ptype.name()))
            return value_f
    if ptype.kind == "bool":
        if value not in (0, 1):
            raise DsdlError("initializer '%s' does not fit bool" % init)
        return value == 1
    if ptype.kind == "uint":
        if not 0 <= value < (1 << ptype.bits):
            raise DsdlError("initializer '%s' does not fit %s" % (init, ptype.name()))
    elif ptype.kind == "int":
        if not -(1 << (ptype.bits - 1)) <= value < (1 << (ptype.bits - 1)):
            raise DsdlError("initializer '%s' does not fit %s" % (init, ptype.name()))
    elif ptype.kind == "float":
        if abs(value) > FLOAT_LIMITS[ptype.bits]:
            raise DsdlError("initializer '%s' overflows %s" % (init, ptype.name()))
        return float(value)
    return value


# ---------------------------------------------------------------------------------------------
# Parser and resolver


def split_comment(line):
    """(code, comment): the line before its comment ('#' to the end; a '#' inside a character
    literal is code) and the comment's text without the '#' (None when there is none)."""
    in_char = False
    i = 0
    while i < len(line):
        c = line[i]
        if in_char:
            if c == "\\":
                i += 1
            elif c == "'":
                in_char = False
        elif c == "'":
            in_char = True
        elif c == "#":
            return line[:i], line[i + 1:]
        i += 1
    return line, None


def strip_comment(line):
    """The line without its comment."""
    return split_comment(line)[0]


def comment_text(comment):
    """A comment's text as documentation: the '#' gone, one leading space and trailing blanks
    dropped, control characters (and a CR of a CRLF line end) removed."""
    text = "".join(c for c in comment if c == "\t" or ord(c) >= 32).rstrip()
    return text[1:] if text.startswith(" ") else text


def assignment_index(line):
    """Index of a constant's '=' (one outside brackets, e.g. not the one of '[<=X]'), else None."""
    depth = 0
    for i, c in enumerate(line):
        if c == "[":
            depth += 1
        elif c == "]":
            depth -= 1
        elif c == "=" and depth == 0:
            return i
    return None


def check_name(name, what):
    if not NAME_RE.match(name):
        raise DsdlError("bad %s '%s' (letters, digits, underscores, starting with a letter)" % (what, name))


def check_full_name(name):
    parts = name.split(".")
    if len(parts) < 2:
        raise DsdlError("bad type name '%s' (want namespace.Type, e.g. fsmc.AttitudeTarget)" % name)
    for p in parts:
        if not NAME_RE.match(p):
            raise DsdlError("bad type name '%s' (dot-separated names of letters, digits, underscores)" % name)
    if len(name) > MAX_FULL_NAME:
        raise DsdlError("type name '%s' longer than %d characters" % (name, MAX_FULL_NAME))


def trim_blank(lines):
    """The comment lines without the empty ones at either end (a lone '#' frames many blocks)."""
    lo, hi = 0, len(lines)
    while lo < hi and not lines[lo].strip():
        lo += 1
    while hi > lo and not lines[hi - 1].strip():
        hi -= 1
    return lines[lo:hi]


class Registry:
    """Finds, parses and caches the types under one or more root directories."""

    def __init__(self, roots):
        self.roots = roots
        self.types = {}
        self.loading = []
        self._dirs = {}

    def _listing(self, directory):
        if directory not in self._dirs:
            try:
                self._dirs[directory] = sorted(os.listdir(directory)) if os.path.isdir(directory) else []
            except OSError as e:
                raise DsdlError("cannot read directory %s: %s" % (directory, e.strerror))
        return self._dirs[directory]

    def find_file(self, full_name):
        parts = full_name.split(".")
        found = []
        for root in self.roots:
            directory = os.path.join(root, *parts[:-1])
            for entry in self._listing(directory):
                m = FILE_RE.match(entry)
                if m and m.group(2) == parts[-1]:
                    found.append(os.path.join(directory, entry))
        if not found:
            raise DsdlError("unknown type %s (no %s/%s.uavcan or %s/<ID>.%s.uavcan under %s)"
                            % (full_name, "/".join(parts[:-1]), parts[-1], "/".join(parts[:-1]),
                               parts[-1], ", ".join(self.roots)))
        if len(found) > 1:
            raise DsdlError("type %s defined more than once: %s" % (full_name, ", ".join(found)))
        return found[0]

    def get(self, full_name, context=""):
        check_full_name(full_name)
        if full_name in self.types:
            return self.types[full_name]
        if full_name in self.loading:
            raise DsdlError("%stype %s nests itself (%s)" % (context, full_name, " -> ".join(self.loading + [full_name])))
        path = self.find_file(full_name)
        self.loading.append(full_name)
        try:
            t = self.parse_file(full_name, path)
        finally:
            self.loading.pop()
        self.types[full_name] = t
        return t

    def all_names(self):
        names = []
        for root in self.roots:
            if not os.path.isdir(root):
                raise DsdlError("root directory %s not found" % root)
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames.sort()
                rel = os.path.relpath(dirpath, root)
                for f in sorted(filenames):
                    m = FILE_RE.match(f)
                    if not m:
                        continue
                    if rel == ".":
                        raise DsdlError("%s: a type must be inside a namespace directory" % os.path.join(dirpath, f))
                    names.append(".".join(rel.split(os.sep) + [m.group(2)]))
        return sorted(set(names))

    def parse_file(self, full_name, path):
        m = FILE_RE.match(os.path.basename(path))
        default_id = int(m.group(1)) if m.group(1) is not None else None
        try:
            with open(path, "rb") as fh:
                raw = fh.read()
        except OSError as e:
            raise DsdlError("cannot read %s: %s" % (path, e.strerror))
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise DsdlError("%s: not UTF-8 text" % path)
        t = CompoundType(full_name, default_id, path)
        # Comments are kept as documentation (they do not enter the signature): the file's first
        # comment block describes the type; a block just above an attribute (no blank line
        # between) and the comment on its line describe that attribute.
        pending = []
        in_header = True
        for lineno, raw_line in enumerate(text.splitlines(), 1):
            code, comment = split_comment(raw_line)
            code = code.strip()
            if not code:
                if comment is not None:
                    pending.append(comment_text(comment))
                    continue
                if in_header and pending:
                    t.doc, pending, in_header = pending, [], False
                pending = []
                continue
            if in_header:
                t.doc, pending, in_header = pending, [], False
            try:
                attribute = self._parse_line(t, code, lineno)
            except DsdlError as e:
                raise DsdlError("%s:%d: %s" % (path, lineno, e))
            if attribute is not None:
                attribute.comments = trim_blank(pending)
                attribute.trailing = comment_text(comment) if comment is not None else None
            pending = []
        t.doc = trim_blank(t.doc)
        where = "%s: " % path
        for part in t.parts:
            if part.union:
                if len(part.fields) < 2:
                    raise DsdlError(where + "a union needs at least two fields")
        if default_id is not None:
            limit = MAX_SERVICE_ID if t.kind == "service" else MAX_MESSAGE_ID
            if default_id > limit:
                raise DsdlError(where + "%s ID %d beyond %d" % (t.kind, default_id, limit))
        self._sign(t)
        return t

    def _parse_line(self, t, line, lineno):
        """Parse one line (no comment, stripped); the Field or Constant it defines, else None."""
        if not line:
            return None
        if any(ord(c) > 126 or (ord(c) < 32 and c != "\t") for c in line):
            raise DsdlError("non-ASCII character outside a comment")
        part = t.parts[-1]
        if line == "---":
            if len(t.parts) == 2:
                raise DsdlError("second service response marker '---'")
            t.parts.append(Part())
            t.normalized_lines.append("---")
            return None
        if line.startswith("@"):
            tokens = line.split()
            if tokens[0] != "@union":
                raise DsdlError("unknown directive '%s' (only @union)" % tokens[0])
            if len(tokens) > 1:
                raise DsdlError("@union takes no arguments")
            if part.union:
                raise DsdlError("@union given twice")
            if part.attributes:
                raise DsdlError("@union must come before the first attribute")
            part.union = True
            t.normalized_lines.append("@union")
            return None
        eq = assignment_index(line)
        if eq is not None:
            return self._parse_constant(part, line[:eq], line[eq + 1:], lineno)
        field = self._parse_field(t, line, lineno)
        part.attributes += 1
        if not field.is_void():
            if field.name in part.names:
                raise DsdlError("name '%s' used twice" % field.name)
            part.names.add(field.name)
        elif part.union:
            raise DsdlError("a union cannot hold a void field")
        part.fields.append(field)
        t.normalized_lines.append(field.normalized())
        return field

    def _parse_constant(self, part, left, init, lineno):
        tokens = left.split()
        if len(tokens) == 3:
            if tokens[0] not in CAST_MODES:
                raise DsdlError("bad cast mode '%s' (saturated or truncated)" % tokens[0])
            tokens = tokens[1:]
        if len(tokens) != 2:
            raise DsdlError("bad constant definition (want: [cast] type NAME = value)")
        type_token, name = tokens
        ptype = parse_primitive(type_token)
        if ptype is None or ptype.kind == "void":
            raise DsdlError("constant type must be a primitive scalar, not '%s'" % type_token)
        check_name(name, "constant name")
        if not init.strip():
            raise DsdlError("constant %s has no value" % name)
        value = check_constant(ptype, init)
        if name in part.names:
            raise DsdlError("name '%s' used twice" % name)
        part.names.add(name)
        part.attributes += 1
        constant = Constant(ptype, name, re.sub(r"^([+-])\s+", r"\1", init.strip()), value, lineno)
        part.constants.append(constant)
        return constant

    def _parse_field(self, t, line, lineno):
        tokens = line.split()
        cast = None
        if tokens[0] in CAST_MODES:
            cast = tokens[0]
            tokens = tokens[1:]
        if len(tokens) == 1:
            ptype = parse_primitive(tokens[0])
            if ptype is not None and ptype.kind == "void":
                if cast is not None:
                    raise DsdlError("a void field takes no cast mode")
                return Field(ptype, None, None, None, lineno)
            raise DsdlError("bad field definition '%s' (want: [cast] type name, or voidN)" % line)
        if len(tokens) != 2:
            raise DsdlError("bad field definition '%s' (want: [cast] type name, or voidN)" % line)
        type_token, name = tokens
        m = TYPE_TOKEN_RE.match(type_token)
        if not m:
            raise DsdlError("bad field type '%s'" % type_token)
        base, op, size_text = m.group(1), m.group(2), m.group(3)
        array = None
        if size_text is not None:
            size = parse_int_literal(size_text.strip())
            if size is None or size_text.strip().startswith(("+", "-")):
                raise DsdlError("bad array size '%s'" % size_text)
            if op is None:
                if size < 1:
                    raise DsdlError("array of less than one item")
                array = ("static", size)
            elif op == "<":
                if size < 2:
                    raise DsdlError("array of less than one item ('[<%d]')" % size)
                array = ("dynamic", size - 1)
            else:
                if size < 1:
                    raise DsdlError("array of less than one item")
                array = ("dynamic", size)
        check_name(name, "field name")
        ptype = parse_primitive(base)
        if ptype is not None:
            if ptype.kind == "void":
                raise DsdlError("a void field has no name and no array")
            return Field(ptype, array, cast or "saturated", name, lineno)
        if cast is not None:
            raise DsdlError("cast mode on nested type '%s'" % base)
        full = base if "." in base else t.namespace + "." + base
        try:
            check_full_name(full)
        except DsdlError:
            raise DsdlError("bad type name '%s'" % base)
        nested = self.get(full)
        if nested.kind == "service":
            raise DsdlError("service type %s cannot be nested" % full)
        return Field(nested, array, None, name, lineno)

    @staticmethod
    def _sign(t):
        t.dsdl_signature = crc64we(t.normalized().encode("ascii"))
        sig = t.dsdl_signature
        for part in t.parts:
            for field in part.fields:
                nested = field.compound()
                if nested is not None:
                    sig = extend_signature(sig, nested.signature)
        t.signature = sig


# ---------------------------------------------------------------------------------------------
# Default data type IDs: the rule a DroneCAN stack applies when it loads several namespaces


ID_FILE_RE = re.compile(r"^([0-9]+)\.([^.]+)\.(?:uavcan|dronecan)$")
KINDS = ("message", "service")
MAX_ID = {"message": 65535, "service": 255}


def file_kind(path):
    """'service' when the definition has a '---' line (comments aside), else 'message'."""
    for line in read_text(path).splitlines():
        if strip_comment(line).strip() == "---":
            return "service"
    return "message"


def list_ids(roots):
    """(full name, kind, ID) of every file <ID>.<Name>.uavcan (or .dronecan) under the roots, sorted
    by kind and ID: only the file names and the '---' line are read, so definitions this parser would
    refuse (other directives, other vendors' conventions) are listed too."""
    rows = []
    for root in roots:
        if not os.path.isdir(root):
            raise DsdlError("root directory %s not found" % root)
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
            rel = os.path.relpath(dirpath, root)
            for f in sorted(filenames):
                m = ID_FILE_RE.match(f)
                if not m or rel == "." or " " in m.group(2):
                    continue
                rows.append((".".join(rel.split(os.sep) + [m.group(2)]), file_kind(os.path.join(dirpath, f)),
                             int(m.group(1))))
    return sorted(set(rows), key=lambda r: (KINDS.index(r[1]), r[2], r[0]))


def read_id_list(path):
    """Rows NAME KIND ID of a list such as dsdl/public_ids.txt ('#' starts a comment)."""
    rows = []
    for lineno, raw in enumerate(read_text(path).splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cols = line.split()
        if len(cols) != 3 or cols[1] not in KINDS or not cols[2].isdigit():
            raise DsdlError("%s:%d: want NAME KIND ID (KIND message or service), got '%s'" % (path, lineno, line))
        check_full_name(cols[0])
        dtid = int(cols[2])
        if dtid > MAX_ID[cols[1]]:
            raise DsdlError("%s:%d: %s ID %d beyond %d" % (path, lineno, cols[1], dtid, MAX_ID[cols[1]]))
        rows.append((cols[0], cols[1], dtid))
    if not rows:
        raise DsdlError("%s: no rows" % path)
    return rows


def id_collisions(ours, public):
    """The problems a DroneCAN stack loading our namespaces beside the public ones meets:
    - one of our types sharing (kind, default ID) with another type, ours or public
      ("Redefinition of data type ID"), unless the other is the same full name (a standard type
      copied into dsdl/ is that type, and the public definitions' own duplicates are not ours);
    - one of our copies of a public type with another kind or ID than the public one.
    ours, public: lists of (full name, kind, ID). Returns (problems, public-only duplicates)."""
    problems = []
    public_names = {}
    by_key = {}
    for name, kind, dtid in public:
        public_names.setdefault(name, set()).add((kind, dtid))
        by_key.setdefault((kind, dtid), set()).add(name)
    for name, kind, dtid in ours:
        if name in public_names and (kind, dtid) not in public_names[name]:
            problems.append("%s is %s %d here but %s in the public definitions" % (
                name, kind, dtid, ", ".join("%s %d" % k for k in sorted(public_names[name]))))
    own = {}
    for name, kind, dtid in ours:
        own.setdefault((kind, dtid), set()).add(name)
    for key in sorted(own, key=lambda k: (KINDS.index(k[0]), k[1])):
        names = own[key]
        if len(names) > 1:
            problems.append("%s ID %d defined twice in our namespaces: %s" % (key[0], key[1], ", ".join(sorted(names))))
        for name in sorted(names):
            if name in public_names:
                continue  # a copy of a public type: its ID's other users are the public list's own affair
            others = sorted(by_key.get(key, set()) - {name})
            if others:
                problems.append("%s ID %d of %s is taken by the public %s" % (key[0], key[1], name, ", ".join(others)))
    duplicates = sorted((k, sorted(v)) for k, v in by_key.items() if len(v) > 1)
    return problems, duplicates


def check_ids(registry, public_path):
    public = read_id_list(public_path)
    ours = []
    for name in registry.all_names():
        t = registry.get(name)
        if t.default_id is not None:
            ours.append((t.full_name, t.kind, t.default_id))
    problems, duplicates = id_collisions(ours, public)
    for (kind, dtid), names in duplicates:
        print("note: public %s ID %d is used by %s (not ours)" % (kind, dtid, ", ".join(names)))
    for name, kind, dtid in ours:
        print("%s %s %s %d" % ("ok" if not any(name in p for p in problems) else "COLLISION", name, kind, dtid))
    for p in problems:
        print("COLLISION %s" % p)
    if problems:
        raise DsdlError("%d data type ID collision(s) with %s: a DroneCAN stack loading both refuses "
                        "\"Redefinition of data type ID\"" % (len(problems), public_path))
    print("no ID collision: %d fixed-ID types of ours against %d public definitions" % (len(ours), len(public)))


# ---------------------------------------------------------------------------------------------
# Output and tables


def fmt_id(t):
    return "-" if t.default_id is None else str(t.default_id)


def fmt_sig(value):
    return "0x%016X" % value


def fmt_sizes(t):
    return "/".join(str(n) for n in t.max_payload())


def line_for(t, sizes):
    out = "%s %s %s" % (t.full_name, fmt_id(t), fmt_sig(t.signature))
    return out + (" " + fmt_sizes(t) if sizes else "")


def read_text(path):
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except OSError as e:
        raise DsdlError("cannot read %s: %s" % (path, e.strerror))


def check_table(registry, path):
    """Table lines: NAME ID SIGNATURE [MAX_PAYLOAD] ('-' for no ID / not checked); '#' comments."""
    failures = 0
    rows = 0
    for lineno, raw in enumerate(read_text(path).splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cols = line.split()
        if len(cols) not in (3, 4):
            raise DsdlError("%s:%d: want NAME ID SIGNATURE [MAX_PAYLOAD]" % (path, lineno))
        name, want_id, want_sig = cols[0], cols[1], cols[2]
        try:
            want_sig_v = int(want_sig, 16)
        except ValueError:
            raise DsdlError("%s:%d: bad signature '%s'" % (path, lineno, want_sig))
        t = registry.get(name)
        rows += 1
        problems = []
        if want_id != fmt_id(t):
            problems.append("ID %s, table %s" % (fmt_id(t), want_id))
        if want_sig_v != t.signature:
            problems.append("signature %s, table %s" % (fmt_sig(t.signature), fmt_sig(want_sig_v)))
        if len(cols) == 4 and cols[3] != "-" and cols[3] != fmt_sizes(t):
            problems.append("max payload %s B, table %s B" % (fmt_sizes(t), cols[3]))
        if problems:
            failures += 1
            print("MISMATCH %s: %s" % (name, "; ".join(problems)))
        else:
            print("ok %s" % line_for(t, len(cols) == 4 and cols[3] != "-"))
    if rows == 0:
        raise DsdlError("%s: no table rows" % path)
    if failures:
        raise DsdlError("%d of %d types in %s differ" % (failures, rows, path))
    print("all %d types match %s" % (rows, path))


# The specification's two normalisation examples (message and service type A in namespace root).
SPEC_MESSAGE = """#
# A header comment.
# Note that the formatting is broken deliberately.
#

@union

float16 foo

float16 BAR    = 12.34  # This is BAR
truncated uint8    bar

int32  FOO =   - 42
"""
SPEC_MESSAGE_NORMALIZED = "root.A\n@union\nsaturated float16 foo\ntruncated uint8 bar"
SPEC_SERVICE = """#
# A header comment.
# Note that the formatting is broken deliberately.
#

B foobar
float16 foo
float16 BAR    = 12.34  # This is BAR
---

truncated uint8    foo
int32  BAR =   -42
root.ns1.B baz
"""
SPEC_SERVICE_NORMALIZED = ("root.A\nroot.B foobar\nsaturated float16 foo\n---\ntruncated uint8 foo\n"
                           "root.ns1.B baz")


def self_test():
    failures = []

    def expect(what, got, want):
        if got != want:
            failures.append("%s: got %r, want %r" % (what, got, want))
        else:
            print("ok %s" % what)

    expect("CRC-64-WE check value of '123456789'", fmt_sig(crc64we(b"123456789")), fmt_sig(CHECK_VALUE))
    split = Crc64We().add(b"1234")
    expect("CRC-64-WE continued from a value", fmt_sig(Crc64We(start=split.value()).add(b"56789").value()),
           fmt_sig(CHECK_VALUE))
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "m", "root"))
        os.makedirs(os.path.join(tmp, "s", "root", "ns1"))
        files = {("m", "root", "A.uavcan"): SPEC_MESSAGE, ("s", "root", "1.A.uavcan"): SPEC_SERVICE,
                 ("s", "root", "B.uavcan"): "uint8 x\n", ("s", "root", "ns1", "B.uavcan"): "uint8 y\n"}
        for parts, content in files.items():
            with open(os.path.join(tmp, *parts), "w") as fh:
                fh.write(content)
        msg = Registry([os.path.join(tmp, "m")]).get("root.A")
        expect("spec message example normalised", msg.normalized(), SPEC_MESSAGE_NORMALIZED)
        expect("no nested types: data type signature = DSDL signature", msg.signature, msg.dsdl_signature)
        srv = Registry([os.path.join(tmp, "s")]).get("root.A")
        expect("spec service example normalised", srv.normalized(), SPEC_SERVICE_NORMALIZED)
        b1 = Registry([os.path.join(tmp, "s")]).get("root.B").signature
        b2 = Registry([os.path.join(tmp, "s")]).get("root.ns1.B").signature
        want = extend_signature(extend_signature(crc64we(SPEC_SERVICE_NORMALIZED.encode()), b1), b2)
        expect("service example: nested types extend in field order (request, then response)", fmt_sig(srv.signature), fmt_sig(want))
    if failures:
        for f in failures:
            print("FAIL %s" % f)
        raise DsdlError("self-test: %d check(s) failed" % len(failures))
    print("self-test passed")


def default_root():
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "dsdl")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="dsdl_signature.py",
                                 description="DroneCAN (UAVCAN v0) DSDL data type signatures.")
    ap.add_argument("--root", action="append", metavar="DIR",
                    help="directory holding root namespaces (repeatable; default: the repo's dsdl/)")
    ap.add_argument("types", nargs="*", metavar="TYPE", help="full type names, e.g. fsmc.AttitudeTarget")
    ap.add_argument("--all", action="store_true", help="every type under the root(s)")
    ap.add_argument("--check", metavar="TABLE", help="compare with TABLE (NAME ID SIGNATURE [MAX_PAYLOAD])")
    ap.add_argument("--self-test", action="store_true", help="CRC check value and the spec's examples")
    ap.add_argument("--check-ids", metavar="LIST", help="fail when a default ID of ours is a public type's "
                    "(LIST: NAME KIND ID lines, e.g. dsdl/public_ids.txt)")
    ap.add_argument("--list-ids", action="store_true", help="print NAME KIND ID of every <ID>.<Name> file "
                    "under the root(s) (the public list's rows)")
    ap.add_argument("--normalized", action="store_true", help="also print each normalised definition")
    ap.add_argument("--sizes", action="store_true", help="append the maximum payload in bytes")
    args = ap.parse_args(argv)
    if not (args.types or args.all or args.check or args.self_test or args.check_ids or args.list_ids):
        ap.error("give TYPE..., --all, --check, --check-ids, --list-ids or --self-test")
    try:
        if args.self_test:
            self_test()
        roots = args.root or [default_root()]
        for r in roots:
            if not os.path.isdir(r):
                raise DsdlError("root directory %s not found" % r)
        if args.list_ids:
            for name, kind, dtid in list_ids(roots):
                print("%-55s %-8s %d" % (name, kind, dtid))
        registry = Registry(roots)
        if args.check_ids:
            check_ids(registry, args.check_ids)
        names = list(args.types)
        if args.all:
            names += registry.all_names()
        seen_ids = {}
        for name in names:
            t = registry.get(name)
            if args.all and t.default_id is not None:
                key = (t.kind, t.default_id)
                if key in seen_ids and seen_ids[key] != t.full_name:
                    raise DsdlError("%s ID %d used by both %s and %s" % (t.kind, t.default_id, seen_ids[key], t.full_name))
                seen_ids[key] = t.full_name
            print(line_for(t, args.sizes))
            if args.normalized:
                for nl in t.normalized().split("\n"):
                    print("    " + nl)
        if args.check:
            check_table(registry, args.check)
    except DsdlError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
