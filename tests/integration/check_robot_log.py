#!/usr/bin/python3
"""Checks a candump log of motiond's CAN output against the robot's limits.

usage: check_robot_log.py LOG CAN_TOML URDF SAFETY_TOML RATE_HZ [SUMMARY ...]

Decodes every MIT command frame (docs/can.md) of the joints in CAN_TOML, and fails (exit 1) if
a commanded position is outside the safety limits (URDF limits shrunk by position_margin,
or [safety.joint_limits.<name>] min/max_position) - except while a joint that starts outside
(the motors' measured pose) moves monotonically into them - or two consecutive commands of a joint move
faster than its max_velocity at the output rate. Damping frames (kp = 0, sent while motors are
disabled) carry no target and are skipped. Each SUMMARY (simmotors --summary) must show commands
for every motor and a bounded tracking error.
"""
import re
import sys
import tomllib
import xml.etree.ElementTree as ET

SPECIAL = {bytes.fromhex("FFFFFFFFFFFFFF" + s) for s in ("FC", "FD", "FE")}
LINE = re.compile(r"^\((\d+)\.(\d+)\) (\S+) ([0-9A-Fa-f]+)#([0-9A-Fa-f]*)$")
QUANT = 1e-3  # rad: 16-bit position quantisation over +-12.5 rad is 3.8e-4


def u2f(x, lo, hi, bits):
    return x * (hi - lo) / ((1 << bits) - 1) + lo


def main():
    log, can_toml, urdf, safety_toml, rate = sys.argv[1:6]
    rate = float(rate)
    summaries = sys.argv[6:]
    can = tomllib.load(open(can_toml, "rb"))
    saf = tomllib.load(open(safety_toml, "rb")).get("safety", {})
    margin = float(saf.get("position_margin", 0.0))
    overrides = saf.get("joint_limits", {})
    default_v = saf.get("default_limits", {}).get("max_velocity")
    limits = {}
    for j in ET.parse(urdf).getroot().iter("joint"):
        lim = j.find("limit")
        if lim is None or j.get("type") not in ("revolute", "prismatic"):
            continue
        limits[j.get("name")] = (float(lim.get("lower")) + margin, float(lim.get("upper")) - margin,
                                 float(lim.get("velocity", "0")) or default_v)
    for name, o in overrides.items():
        if name in limits:
            lo, hi, v = limits[name]
            limits[name] = (o.get("min_position", lo), o.get("max_position", hi),
                            o.get("max_velocity", v))
    by_id = {}
    for j in can["joints"]:
        m = can["models"][j["model"]]
        by_id[int(j["id"])] = (j["name"], m, float(j.get("sign", 1.0)), float(j.get("offset", 0.0)))

    last = {}
    entered = set()
    entry = 0
    n_cmd = n_lines = 0
    bad = []
    worst_v = 0.0
    for ln, line in enumerate(open(log), 1):
        line = line.strip()
        if not line.startswith("("):
            continue
        mo = LINE.match(line)
        if not mo:
            bad.append(f"{log}:{ln}: unparsable line: {line}")
            continue
        n_lines += 1
        cid, data = int(mo.group(4), 16), bytes.fromhex(mo.group(5))
        if cid not in by_id or len(data) != 8 or data in SPECIAL:
            continue
        name, m, sign, off = by_id[cid]
        p = u2f((data[0] << 8) | data[1], -m["p"], m["p"], 16)
        kp = u2f((data[3] & 0xF) << 8 | data[4], 0.0, m["kp_max"], 12)
        if kp < 1e-6:
            last.pop(name, None)  # damping: no target; restart the velocity check after it
            continue
        q = (p - off) * sign
        n_cmd += 1
        lo, hi, vmax = limits[name]
        outside = q < lo - QUANT or q > hi + QUANT
        if not outside:
            entered.add(name)
        elif name not in entered and (name not in last or
                                      abs(min(max(q, lo), hi) - q) <=
                                      abs(min(max(last[name], lo), hi) - last[name]) + QUANT):
            # The layer starts where the motors are (replies to the enable frames); a start
            # outside the margins is left monotonically, within the limits, then never again.
            entry += 1
        else:
            bad.append(f"{log}:{ln}: {name} position {q:.4f} outside [{lo:.4f}, {hi:.4f}]")
        if name in last:
            v = abs(q - last[name]) * rate
            worst_v = max(worst_v, v / vmax)
            if v > vmax * 1.05 + 2 * QUANT * rate:
                bad.append(f"{log}:{ln}: {name} moves {v:.3f} rad/s > max_velocity {vmax}")
        last[name] = q
    print(f"check_robot_log: {n_lines} frames, {n_cmd} position commands, "
          f"worst velocity {worst_v:.2f} of max_velocity, {entry} commands entering the limits "
          f"from the measured start pose, {len(bad)} violations")
    if n_cmd == 0:
        bad.append(f"{log}: no position command (motors never enabled?)")
    for s in summaries:
        text = open(s).read()
        rows = [r.split() for r in text.splitlines()[1:] if r and not r.startswith("simmotors:")]
        idle = [r[0] for r in rows if int(r[1]) == 0]
        if idle or len(rows) != len(by_id):
            bad.append(f"{s}: motors without commands: {idle} ({len(rows)} of {len(by_id)} rows)")
        mo = re.search(r"mean_rms_error_rad=([\d.]+) max_error_rad=([\d.]+)", text)
        if not mo or float(mo.group(1)) > 0.1 or float(mo.group(2)) > 0.5:
            bad.append(f"{s}: tracking error not bounded (mean RMS <= 0.1, max <= 0.5 rad)")
        print(s + ": " + (mo.group(0) if mo else "no summary line"))
    for b in bad[:20]:
        print(b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
