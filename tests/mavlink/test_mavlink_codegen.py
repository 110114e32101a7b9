#!/usr/bin/env python3
"""tools/mavlink_codegen.py: its --print on mavlink/ against MAVLink's figures (codegen_pinned.txt),
the generator's rules on hand-made definitions (field order, extensions, CRC_EXTRA), determinism,
and its one-line errors. Python 3 standard library only."""
import contextlib
import io
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TOOL = os.path.join(ROOT, "tools", "mavlink_codegen.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))
import mavlink_codegen as gen  # noqa: E402


def run(*args):
    """The tool as a program (its command line, its exit status)."""
    return subprocess.run([sys.executable, TOOL, *args], capture_output=True, text=True)


class Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def run_here(*args):
    """The tool's main() in this process (the same code path, without a Python start-up each)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = gen.main(list(args))
        except SystemExit as e:  # argparse
            rc = e.code
    return Result(rc, out.getvalue(), err.getvalue())


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def write(d, name, text):
    path = os.path.join(d, name)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


MINI = """<?xml version="1.0"?>
<mavlink><version>3</version><messages>
<message id="{id}" name="{name}">
{fields}
</message></messages></mavlink>
"""


class Pinned(unittest.TestCase):
    def test_print_matches_mavlinks_figures(self):
        with open(os.path.join(HERE, "codegen_pinned.txt"), encoding="utf-8") as f:
            pinned = [l.strip() for l in f if l.strip() and not l.startswith("#")]
        r = run("--xml", os.path.join(ROOT, "mavlink", "common.xml"), "--print")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.split("\n")[:-1], pinned)

    def test_self_test(self):
        r = run("--self-test")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(gen.x25(b"123456789"), 0x6F91)


class Rules(unittest.TestCase):
    def load(self, fields, name="TEST_MSG", msgid=42000):
        with tempfile.TemporaryDirectory() as d:
            p = write(d, "t.xml", MINI.format(id=msgid, name=name, fields=fields))
            msgs, _, _ = gen.load(p)
            return msgs[0]

    def test_order_is_by_type_size_stable_with_extensions_last(self):
        m = self.load('<field type="uint8_t" name="a">.</field>'
                      '<field type="uint16_t[3]" name="b">.</field>'
                      '<field type="double" name="c">.</field>'
                      '<field type="int16_t" name="d">.</field>'
                      '<field type="char[5]" name="e">.</field>'
                      '<field type="float" name="f">.</field>'
                      '<extensions/>'
                      '<field type="uint64_t" name="g">.</field>'
                      '<field type="uint8_t" name="h">.</field>')
        self.assertEqual([f.name for f in m.ordered], ["c", "f", "b", "d", "a", "e", "g", "h"])
        self.assertEqual(m.min_len, 8 + 4 + 6 + 2 + 1 + 5)
        self.assertEqual(m.max_len, m.min_len + 9)

    def test_crc_extra_is_x25_of_name_types_names_and_array_lengths(self):
        m = self.load('<field type="uint8_t" name="a">.</field>'
                      '<field type="float[2]" name="q">.</field>'
                      '<extensions/><field type="uint32_t" name="x">.</field>', name="ABC")
        crc = gen.x25(b"ABC ")
        crc = gen.x25(b"float ", crc)
        crc = gen.x25(b"q ", crc)
        crc = gen.x25(bytes([2]), crc)
        crc = gen.x25(b"uint8_t ", crc)
        crc = gen.x25(b"a ", crc)
        self.assertEqual(m.crc_extra, (crc & 0xFF) ^ (crc >> 8))
        # the extension does not change it
        m2 = self.load('<field type="uint8_t" name="a">.</field><field type="float[2]" name="q">.</field>',
                       name="ABC")
        self.assertEqual(m2.crc_extra, m.crc_extra)

    def test_mavlink_version_field_counts_as_uint8(self):
        m = self.load('<field type="uint8_t_mavlink_version" name="v">.</field>', name="V")
        crc = gen.x25(b"uint8_t ", gen.x25(b"V "))
        crc = gen.x25(b"v ", crc)
        self.assertEqual(m.crc_extra, (crc & 0xFF) ^ (crc >> 8))

    def test_camel_case_names(self):
        self.assertEqual(self.load('<field type="uint8_t" name="a">.</field>', name="SYS_STATUS").cpp_name,
                         "SysStatus")
        self.assertEqual(self.load('<field type="uint8_t" name="a">.</field>', name="STATUSTEXT").cpp_name,
                         "Statustext")

    def test_output_is_deterministic_and_rewritten_only_on_change(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "m.hpp")
            xml = os.path.join(ROOT, "mavlink", "common.xml")
            self.assertEqual(run_here("--xml", xml, "--out", out).returncode, 0)
            first = read(out)
            mtime = os.stat(out).st_mtime_ns
            self.assertEqual(run_here("--xml", xml, "--out", out).returncode, 0)
            self.assertEqual(read(out), first)
            self.assertEqual(os.stat(out).st_mtime_ns, mtime)
            self.assertIn("struct Heartbeat {", first)
            self.assertIn("inline constexpr std::uint16_t MAV_CMD_COMPONENT_ARM_DISARM = 400U;", first)
            self.assertNotIn(d, first)


class Errors(unittest.TestCase):
    def expect_error(self, text, needle):
        with tempfile.TemporaryDirectory() as d:
            p = write(d, "bad.xml", text)
            r = run_here("--xml", p, "--print")
            self.assertEqual(r.returncode, 1)
            self.assertEqual(r.stdout, "")
            lines = r.stderr.strip().split("\n")
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertTrue(lines[0].startswith("mavlink_codegen: "), lines[0])
            self.assertIn(needle, lines[0])

    def test_errors_are_one_line(self):
        self.expect_error("<mavlink><messages>", "not well-formed")
        self.expect_error("<other/>", "not <mavlink>")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="int128_t" name="a">.</field>'),
                          "unknown type 'int128_t'")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="uint8_t[0]" name="a">.</field>'),
                          "array length 0")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="uint8_t[200]" name="a">.</field>'
                                                             '<field type="uint8_t[100]" name="b">.</field>'),
                          "more than 255")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="uint8_t" name="a">.</field>'
                                                             '<field type="uint8_t" name="a">.</field>'),
                          "field 'a' twice")
        self.expect_error(MINI.format(id=16777216, name="X", fields='<field type="uint8_t" name="a">.</field>'),
                          "24 bits")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="uint8_t" name="a" enum="NOPE">.</field>'),
                          "enum NOPE is not defined")
        self.expect_error(MINI.format(id=1, name="X", fields='<field type="uint8_t" name="class">.</field>'),
                          "C++ keyword")
        self.expect_error('<mavlink><messages><message id="1" name="A"><field type="uint8_t" name="a">.</field>'
                          '</message><message id="1" name="B"><field type="uint8_t" name="a">.</field></message>'
                          '</messages></mavlink>', "ID 1 already taken by A")

    def test_missing_file_and_usage(self):
        r = run_here("--xml", os.path.join(tempfile.gettempdir(), "fsmc-no-such-file.xml"), "--print")
        self.assertEqual(r.returncode, 1)
        self.assertIn("cannot read", r.stderr)
        self.assertEqual(len(r.stderr.strip().split("\n")), 1)
        r = run("--xml", os.path.join(ROOT, "mavlink", "common.xml"))  # the real command line
        self.assertEqual(r.returncode, 1)
        self.assertIn("need --xml FILE and --out FILE or --print", r.stderr)


if __name__ == "__main__":
    unittest.main()
