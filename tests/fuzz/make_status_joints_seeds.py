#!/usr/bin/env python3
"""Writes tests/fuzz/status_joints_seeds/: the status and joints messages encoded by this small
msgpack writer, written from docs/protocol.md and independent of the C++ codecs, so that
test_status_joints_codec can compare the C++ bytes with them. Python's standard library only.
"""
import os
import struct
class F32:
    def __init__(s,x): s.x=x
def enc(v):
    if v is None: return b'\xc0'
    if v is True: return b'\xc3'
    if v is False: return b'\xc2'
    # msgpack-c's pack_float writes an integral value as an integer (the encoder we mirror)
    if isinstance(v, F32): return enc(int(v.x)) if float(v.x).is_integer() else b'\xca'+struct.pack('>f', v.x)
    if isinstance(v, float): return b'\xcb'+struct.pack('>d', v)
    if isinstance(v, int):
        if 0 <= v < 128: return bytes([v])
        if 0 <= v < 256: return b'\xcc'+struct.pack('>B', v)
        if 0 <= v < 65536: return b'\xcd'+struct.pack('>H', v)
        if 0 <= v < 2**32: return b'\xce'+struct.pack('>I', v)
        if v >= 0: return b'\xcf'+struct.pack('>Q', v)
        if v >= -32: return struct.pack('b', v)
        if v >= -128: return b'\xd0'+struct.pack('>b', v)
        if v >= -32768: return b'\xd1'+struct.pack('>h', v)
        if v >= -2**31: return b'\xd2'+struct.pack('>i', v)
        return b'\xd3'+struct.pack('>q', v)
    if isinstance(v, str):
        b=v.encode()
        if len(b)<32: return bytes([0xa0|len(b)])+b
        return b'\xd9'+bytes([len(b)])+b
    if isinstance(v, list):
        out = bytes([0x90|len(v)]) if len(v)<16 else b'\xdc'+struct.pack('>H',len(v))
        return out+b''.join(enc(x) for x in v)
    if isinstance(v, dict):
        out = bytes([0x80|len(v)]) if len(v)<16 else b'\xde'+struct.pack('>H',len(v))
        return out+b''.join(enc(k)+enc(x) for k,x in v.items())
    raise TypeError(v)

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "status_joints_seeds")

# The messages test_status_joints_codec builds (seed_joints(), seed_status()); a field added to
# the codec is added here too, then: python3 tests/fuzz/make_status_joints_seeds.py
JOINTS = {"v": 1, "seq": 42, "t_mono_ns": 123456789012, "t_wall_ns": 1700000000000000000,
          "state": "running", "motors_enabled": True, "flags": 4,
          "position": [F32(0.1), F32(-0.2), F32(1.5)], "velocity": [F32(0.0), F32(2.0), F32(-1.0)],
          "root": [F32(0.0), F32(0.0), F32(0.8), F32(0.0), F32(0.0), F32(0.0), F32(1.0)]}
STATUS = {
    "state": "streaming", "model": "flowmdm default", "fake": False, "fps": 30.0, "rate_hz": 50.0,
    "playhead_frame": 120.5, "committed_end": 150, "lead_frames": 29.5, "plan_end": 300,
    "plan_lead_frames": 179.5, "current": {"segment_id": 3, "text": "walk forward"},
    "timeline": [{"segment_id": 3, "text": "walk forward", "start_frame": 90, "end_frame": 210,
                  "idle": False},
                 {"segment_id": 4, "text": "", "start_frame": 210, "end_frame": None, "idle": True}],
    "generator": {"cycles": 12, "last_cycle_ms": 80.0, "ema_cycle_ms": 75.0, "max_cycle_ms": 120.0,
                  "last_mode": "normal", "last_window_frames": 196, "last_steps": 20,
                  "interrupt_cycles": 1, "ema_interrupt_ms": 60.0, "max_interrupt_ms": 60.0,
                  "steps": 20, "lead_target_frames": 45, "realtime_factor": 13.9,
                  "degraded": False, "degradation": "", "errors": 0, "last_error": "",
                  "align_rms_m": 0.001,
                  "jump_guard": {"windows": 12, "jump_windows": 1, "left_windows": 0,
                                 "jumps_spread": 2, "jumps_left": 0, "max_step_before_m": 0.05,
                                 "flickers_smoothed": 1, "flickers_left": 0}},
    "publisher": {"published": 500, "model_frames": 300, "underrun_events": 0,
                  "underrun_ticks": 0, "holding": False, "late_ticks": 1, "lock_misses": 0,
                  "jitter_p50_us": 50.0, "jitter_p99_us": 900.0, "jitter_max_us": 2000.0,
                  "wake_p99_us": 800.0, "work_p99_us": 100.0, "realtime": False,
                  "realtime_error": "EPERM"},
    "stream": {"endpoint": "tcp://127.0.0.1:5556", "messages_sent": 1500, "dropped": 0},
    "robot": {"robot": "g1", "safety_state": "running", "motors_enabled": True, "frames": 500},
    "viewer": {"address": "ws://127.0.0.1:8765", "clients": 1, "connections": 1, "refused": 0,
               "poses": 500, "queue_dropped": 0, "client_dropped": 0, "messages_sent": 2000,
               "bad_requests": 0, "page": "", "page_built": False, "http_requests": 0,
               "commands": 0},
    "security": {"allowed_clients": 2, "accepted": 3, "refused": 7, "refused_unknown_key": 5,
                 "refused_mechanism": 1, "refused_other": 1, "allowlist_reloads": 1,
                 "allowlist_reload_errors": 1, "handshake_succeeded": 3, "handshake_failed": 9,
                 "handshake_failed_mechanism": 4, "handshake_failed_crypto": 3,
                 "handshake_failed_protocol": 1, "handshake_failed_other": 1,
                 "handshake_failed_auth": 7},
    "sinks": [{"name": "can", "sent": 500, "dropped": 0, "errors": 0, "healthy": True}],
    "uptime_s": 10.5, "rss_bytes": 205000000}

if __name__ == "__main__":
    with open(os.path.join(HERE, "joints.msgpack"), "wb") as f:
        f.write(enc(JOINTS))
    with open(os.path.join(HERE, "status.msgpack"), "wb") as f:
        f.write(enc(STATUS))
