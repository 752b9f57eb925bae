#!/usr/bin/env python3
"""scripts/check-layers.py must pass on the tree and fail on each kind of wrong include.

The wrong includes go into copies (a temporary folder), never into the tree: a copy of the
real modules with one upward include added, and small made-up trees for the other cases.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                       os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "check-layers.py")


def run(root, table=None):
    cmd = [sys.executable, SCRIPT, "--root", root]
    if table:
        cmd += ["--table", table]
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def write(root, rel, text=""):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "a", encoding="utf-8") as f:
        f.write(text)


class CheckLayers(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="check_layers_")

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def small_tree(self):
        """core (0) <- safety, stream (2) <- engine (6), with a table for just these."""
        t = os.path.join(self.tmp, "small")
        for m in ("runtime/core", "runtime/safety", "runtime/stream", "runtime/engine"):
            write(t, m + "/CMakeLists.txt")
        write(t, "runtime/CMakeLists.txt")
        write(t, "runtime/core/status.hpp", "#pragma once\n#include <string>\n")
        write(t, "runtime/safety/limits.hpp", '#include "runtime/core/status.hpp"\n')
        write(t, "runtime/stream/timeline.hpp", '#include "runtime/core/status.hpp"\n')
        write(t, "runtime/engine/runtime.cpp",
              '#include "runtime/safety/limits.hpp"\n#include "runtime/stream/timeline.hpp"\n'
              '#include "local.hpp"\n')
        table = os.path.join(t, "layers.txt")
        write(t, "layers.txt", "0 runtime/core\n2 runtime/safety\n2 runtime/stream\n"
                               "6 runtime/engine\n")
        return t, table

    def test_the_tree_is_clean(self):
        rc, out = run(ROOT)
        self.assertEqual(rc, 0, out)
        self.assertIn("every include points to a lower layer", out)

    def test_an_upward_include_in_a_copy_of_the_tree_fails(self):
        copy = os.path.join(self.tmp, "tree")
        for top in ("runtime", "retarget", "transports"):
            shutil.copytree(os.path.join(ROOT, top), os.path.join(copy, top))
        shutil.copytree(os.path.join(ROOT, "scripts"), os.path.join(copy, "scripts"))
        self.assertEqual(run(copy)[0], 0, "the copy itself must be clean")
        # The deliberately wrong include: the transports' msgpack codecs reaching up into the
        # daemon's engine.
        write(copy, "transports/msgpack/value.cpp", '\n#include "runtime/engine/runtime.hpp"\n')
        rc, out = run(copy)
        self.assertEqual(rc, 1, out)
        self.assertIn("transports/msgpack/value.cpp:", out)
        self.assertIn("transports/msgpack (layer 2) includes runtime/engine/runtime.hpp of "
                      "runtime/engine (layer 6): upward", out)

    def test_a_clean_small_tree_passes(self):
        t, table = self.small_tree()
        rc, out = run(t, table)
        self.assertEqual(rc, 0, out)

    def test_upward_include_fails(self):
        t, table = self.small_tree()
        write(t, "runtime/core/status.hpp", '#include "runtime/engine/runtime.hpp"\n')
        rc, out = run(t, table)
        self.assertEqual(rc, 1, out)
        self.assertIn("runtime/core/status.hpp:3: runtime/core (layer 0) includes", out)
        self.assertIn("upward", out)

    def test_sideways_include_fails(self):
        t, table = self.small_tree()
        write(t, "runtime/safety/limits.hpp", '#include "runtime/stream/timeline.hpp"\n')
        rc, out = run(t, table)
        self.assertEqual(rc, 1, out)
        self.assertIn("sideways (same layer)", out)

    def test_module_missing_from_the_table_fails(self):
        t, table = self.small_tree()
        write(t, "runtime/newthing/CMakeLists.txt")
        write(t, "runtime/newthing/thing.cpp", '#include "runtime/core/status.hpp"\n')
        rc, out = run(t, table)
        self.assertEqual(rc, 1, out)
        self.assertIn("runtime/newthing: module not in", out)

    def test_a_folder_without_cxx_is_no_module(self):
        t, table = self.small_tree()
        write(t, "runtime/stream/web/CMakeLists.txt")  # e.g. a page built with npm
        write(t, "runtime/stream/web/index.js", "export {};\n")
        rc, out = run(t, table)
        self.assertEqual(rc, 0, out)

    def test_stale_table_entry_fails(self):
        t, table = self.small_tree()
        write(t, "layers.txt", "3 runtime/gone\n")
        rc, out = run(t, table)
        self.assertEqual(rc, 1, out)
        self.assertIn("runtime/gone is listed but is no module folder", out)

    def test_include_of_tests_or_unknown_paths_fails(self):
        t, table = self.small_tree()
        write(t, "runtime/stream/timeline.hpp",
              '#include "tests/support/helper.hpp"\n#include "runtime/nowhere/x.hpp"\n')
        rc, out = run(t, table)
        self.assertEqual(rc, 1, out)
        self.assertIn("modules never include tests", out)
        self.assertIn("includes runtime/nowhere/x.hpp, which is in no module", out)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]], verbosity=2)
