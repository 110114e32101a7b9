#!/usr/bin/env python3
"""The project's default data type IDs against every public DroneCAN definition (CTest: dsdl.ids).

    /usr/bin/python3 tests/dsdl/test_dsdl_ids.py

A DroneCAN stack (pydronecan, the DroneCAN GUI tool) loads the standard and vendor namespaces and
refuses a second type with the same kind and default ID ("Redefinition of data type ID"). This test
loads dsdl/'s roots as tools/dsdl_signature.py parses them and the public list dsdl/public_ids.txt
(the public DroneCAN DSDL repository's fixed-ID definitions, copied as facts), and fails on any
collision; the other cases show that it fails where it must (the vendor type at its old ID 20000,
ardupilot.indication.SafetyState's). Python 3 standard library only.
"""
import io
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from contextlib import redirect_stdout

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(os.path.dirname(HERE))
TOOL = os.path.join(SRC, "tools", "dsdl_signature.py")
DSDL = os.path.join(SRC, "dsdl")
PUBLIC = os.path.join(DSDL, "public_ids.txt")
sys.path.insert(0, os.path.join(SRC, "tools"))
import dsdl_signature as ds  # noqa: E402

ATT = "20720.AttitudeTarget.uavcan"


def check(root, public=PUBLIC):
    """(ok, printed lines, error text) of --check-ids on a root."""
    out = io.StringIO()
    try:
        with redirect_stdout(out):
            ds.check_ids(ds.Registry([root]), public)
    except ds.DsdlError as e:
        return False, out.getvalue().splitlines(), str(e)
    return True, out.getvalue().splitlines(), ""


class Copy:
    """dsdl/ copied into a temporary directory, to edit."""

    def __enter__(self):
        self.tmp = tempfile.mkdtemp()
        self.root = os.path.join(self.tmp, "dsdl")
        shutil.copytree(DSDL, self.root)
        return self

    def __exit__(self, *exc):
        shutil.rmtree(self.tmp)

    def move(self, rel_from, rel_to):
        os.rename(os.path.join(self.root, rel_from), os.path.join(self.root, rel_to))

    def write(self, rel, text):
        with open(os.path.join(self.root, rel), "w") as fh:
            fh.write(text)


class ProjectIds(unittest.TestCase):
    def test_the_committed_types_collide_with_nothing(self):
        ok, lines, err = check(DSDL)
        self.assertTrue(ok, err)
        self.assertIn("ok fsmc.AttitudeTarget message 20720", lines)
        self.assertIn("ok ardupilot.indication.SafetyState message 20000", lines)
        self.assertEqual(lines[-1], "no ID collision: 18 fixed-ID types of ours against 160 public definitions")

    def test_the_vendor_id_is_in_the_vendor_range_and_free_of_every_public_type(self):
        t = ds.Registry([DSDL]).get("fsmc.AttitudeTarget")
        self.assertEqual((t.kind, t.default_id), ("message", 20720))
        self.assertTrue(20000 <= t.default_id <= 20999)
        public = ds.read_id_list(PUBLIC)
        self.assertEqual([r for r in public if r[2] == 20720], [])
        self.assertFalse(any(r[0].startswith("fsmc.") for r in public))

    def test_the_old_id_20000_fails_against_safetystate_and_the_siyi_heartbeat(self):
        with Copy() as c:
            c.move("fsmc/" + ATT, "fsmc/20000.AttitudeTarget.uavcan")
            ok, lines, err = check(c.root)
        self.assertFalse(ok)
        self.assertEqual(err, "2 data type ID collision(s) with %s: a DroneCAN stack loading both refuses "
                              "\"Redefinition of data type ID\"" % PUBLIC)
        self.assertIn("COLLISION message ID 20000 defined twice in our namespaces: "
                      "ardupilot.indication.SafetyState, fsmc.AttitudeTarget", lines)
        self.assertIn("COLLISION message ID 20000 of fsmc.AttitudeTarget is taken by the public "
                      "ardupilot.indication.SafetyState, uavcan.equipment.esc.siyi.SIYI_ESC_NodeHeartbeat", lines)

    def test_a_public_vendor_id_fails_even_when_dsdl_does_not_hold_that_type(self):
        with Copy() as c:
            c.move("fsmc/" + ATT, "fsmc/20540.AttitudeTarget.uavcan")
            ok, lines, err = check(c.root)
        self.assertFalse(ok)
        self.assertIn("COLLISION message ID 20540 of fsmc.AttitudeTarget is taken by the public ion.ModuleStatus", lines)
        self.assertTrue(err.startswith("1 data type ID collision(s)"), err)

    def test_the_kind_is_part_of_the_key(self):
        with Copy() as c:
            c.write("fsmc/10.Ping.uavcan", "uint8 x\n")  # message 10: free
            ok, _, err = check(c.root)
            self.assertTrue(ok, err)
            c.write("fsmc/10.Ping.uavcan", "uint8 x\n---\nuint8 y\n")  # service 10: param.ExecuteOpcode's
            ok, lines, _ = check(c.root)
        self.assertFalse(ok)
        self.assertIn("COLLISION service ID 10 defined twice in our namespaces: fsmc.Ping, "
                      "uavcan.protocol.param.ExecuteOpcode", lines)

    def test_a_copied_standard_type_must_keep_its_public_id(self):
        with Copy() as c:
            c.move("uavcan/protocol/341.NodeStatus.uavcan", "uavcan/protocol/342.NodeStatus.uavcan")
            ok, lines, _ = check(c.root)
        self.assertFalse(ok)
        self.assertIn("COLLISION uavcan.protocol.NodeStatus is message 342 here but message 341 in the public "
                      "definitions", lines)

    def test_the_public_lists_own_duplicates_are_noted_not_failed(self):
        ok, lines, _ = check(DSDL)
        self.assertTrue(ok)
        self.assertIn("note: public message ID 20000 is used by ardupilot.indication.SafetyState, "
                      "uavcan.equipment.esc.siyi.SIYI_ESC_NodeHeartbeat (not ours)", lines)


class Tool(unittest.TestCase):
    def run_tool(self, *args):
        p = subprocess.run([sys.executable, TOOL] + list(args), capture_output=True, text=True)
        return p.returncode, p.stdout, p.stderr

    def test_cli_exit_status_and_one_error_line(self):
        code, _, err = self.run_tool("--root", DSDL, "--check-ids", PUBLIC)
        self.assertEqual((code, err), (0, ""))
        with tempfile.TemporaryDirectory() as tmp:
            bad = os.path.join(tmp, "list.txt")
            with open(bad, "w") as fh:
                fh.write("# header\nuavcan.protocol.NodeStatus message\n")
            code, _, err = self.run_tool("--root", DSDL, "--check-ids", bad)
            self.assertEqual(code, 1)
            self.assertEqual(err, "dsdl_signature: error: %s:2: want NAME KIND ID (KIND message or service), "
                                  "got 'uavcan.protocol.NodeStatus message'\n" % bad)
            with open(bad, "w") as fh:
                fh.write("a.B service 256\n")
            code, _, err = self.run_tool("--root", DSDL, "--check-ids", bad)
            self.assertEqual((code, err), (1, "dsdl_signature: error: %s:1: service ID 256 beyond 255\n" % bad))

    def test_list_ids_reads_names_and_the_service_marker_only(self):
        with tempfile.TemporaryDirectory() as tmp:
            ns = os.path.join(tmp, "vendor", "esc")
            os.makedirs(ns)
            for name, text in {"20500.Status.uavcan": "OVERRIDE_SIGNATURE 0x1\nuint8 x\n",
                               "201.Set.uavcan": "uint8 a\n  ---   # request, then response\nuint8 b\n",
                               "20501.Other.dronecan": "uint8 x # --- not a marker\n",
                               "102.Copy - Copy.uavcan": "# no valid name\n",
                               "Nested.uavcan": "uint8 x\n"}.items():
                with open(os.path.join(ns, name), "w") as fh:
                    fh.write(text)
            self.assertEqual(ds.list_ids([tmp]), [("vendor.esc.Status", "message", 20500),
                                                  ("vendor.esc.Other", "message", 20501),
                                                  ("vendor.esc.Set", "service", 201)])


if __name__ == "__main__":
    unittest.main(verbosity=2)
