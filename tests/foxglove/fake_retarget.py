#!/usr/bin/python3
"""Writes a retarget config for motiond --fake: the fake generator's stick figure has no toes, so
the foot-pitch orientation tasks (on Toes_*) are dropped; everything else is the shipped file,
with its URDF given as an absolute path. Usage: fake_retarget.py IN.toml URDF OUT.toml"""
import os
import re
import sys


def main():
    src, urdf, out = sys.argv[1:4]
    chunks = open(src).read().split("[[task]]")
    head = re.sub(r'urdf = "[^"]*"', 'urdf = "%s"' % os.path.abspath(urdf), chunks[0], count=1)
    body = []
    for c in chunks[1:]:
        if "Toes_" in c:
            c = re.sub(r"orientation_weight.*\n", "", c.split("[task.orientation]")[0])
        body.append(c)
    open(out, "w").write("[[task]]".join([head] + body))


if __name__ == "__main__":
    main()
