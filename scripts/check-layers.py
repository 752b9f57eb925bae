#!/usr/bin/env python3
"""Fails when a module includes a module of its own or a higher layer (scripts/layers.txt).

The one rule of the layout (docs/architecture.md): a file includes only its own module and
modules of lower layers. A module is a folder with a CMakeLists.txt and C++ sources under
runtime/, retarget/ or transports/ (transports/ itself holds the Sink interface); runtime/app/<program> are the
programs. Every module must be in the table and every table entry must exist, so a new folder
cannot slip past the rule. Only quoted includes that name a path from the repository root are
looked at (system headers and includes relative to the file's own folder stay in the module).

  scripts/check-layers.py [--root DIR] [--table FILE]     exit 0 clean, 1 violations, 2 usage
"""
import argparse
import os
import re
import sys

TOPS = ("runtime", "retarget", "transports")
SOURCES = (".cpp", ".hpp", ".h", ".cc", ".in")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def read_table(path):
    layers = {}
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            if len(parts) < 2 or not parts[0].isdigit():
                raise SystemExit(f"{path}:{n}: expected '<layer> <module> [what]'")
            if parts[1] in layers:
                raise SystemExit(f"{path}:{n}: {parts[1]} listed twice")
            layers[parts[1]] = int(parts[0])
    return layers


def find_modules(root):
    mods = []
    for top in TOPS:
        base = os.path.join(root, top)
        if not os.path.isdir(base):
            continue
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames.sort()
            rel = os.path.relpath(dirpath, root).replace(os.sep, "/")
            if "CMakeLists.txt" not in filenames:
                continue
            # runtime/ and retarget/ only add their sub-folders; transports/ also holds the
            # interface headers every transport implements.
            if rel in ("runtime", "retarget", "runtime/app"):
                continue
            # A folder that only builds something else (e.g. a web page with npm) holds no C++
            # of its own: its files, if any, stay with the module around it.
            if not any(fn.endswith(SOURCES) for fn in filenames):
                continue
            mods.append(rel)
    return mods


def module_of(path, mods):
    best = None
    for m in mods:
        if path == m or path.startswith(m + "/"):
            if best is None or len(m) > len(best):
                best = m
    return best


def check(root, table_path):
    layers = read_table(table_path)
    mods = find_modules(root)
    problems = []
    for m in mods:
        if m not in layers:
            problems.append(f"{m}: module not in {table_path} (give it a layer)")
    for m in layers:
        if m not in mods:
            problems.append(f"{table_path}: {m} is listed but is no module folder (stale entry)")
    for top in TOPS:
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
            dirnames.sort()
            for fn in sorted(filenames):
                if not fn.endswith(SOURCES):
                    continue
                full = os.path.join(dirpath, fn)
                rel = os.path.relpath(full, root).replace(os.sep, "/")
                own = module_of(rel, mods)
                if own is None:
                    problems.append(f"{rel}: source file outside any module")
                    continue
                with open(full, encoding="utf-8", errors="replace") as f:
                    for n, line in enumerate(f, 1):
                        r = INCLUDE.match(line)
                        if not r:
                            continue
                        inc = r.group(1)
                        if inc.startswith("tests/") or inc.startswith("bench/"):
                            problems.append(f"{rel}:{n}: includes {inc}: modules never include "
                                            "tests or benchmarks")
                            continue
                        if not inc.startswith(tuple(t + "/" for t in TOPS)):
                            continue  # system-style or relative to the file's own folder
                        target = module_of(inc, mods)
                        if target is None:
                            problems.append(f"{rel}:{n}: includes {inc}, which is in no module")
                            continue
                        if target == own or own not in layers or target not in layers:
                            continue
                        lo, lt = layers[own], layers[target]
                        if lt >= lo:
                            way = "sideways (same layer)" if lt == lo else "upward"
                            problems.append(
                                f"{rel}:{n}: {own} (layer {lo}) includes {inc} of {target} "
                                f"(layer {lt}): {way}; a module includes only lower layers")
    return mods, problems


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.dirname(here))
    ap.add_argument("--table", default=None, help="default: ROOT/scripts/layers.txt")
    a = ap.parse_args()
    table = a.table or os.path.join(a.root, "scripts", "layers.txt")
    mods, problems = check(a.root, table)
    for p in problems:
        print("check-layers: " + p)
    if problems:
        print(f"check-layers: {len(problems)} problem(s); the layers are in {table} and "
              "docs/architecture.md")
        return 1
    print(f"check-layers: {len(mods)} modules, every include points to a lower layer")
    return 0


if __name__ == "__main__":
    sys.exit(main())
