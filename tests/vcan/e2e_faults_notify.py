#!/usr/bin/env python3
"""Stands in for systemd's notification socket in the vcan fault test (e2e_faults_test.sh).

Binds an AF_UNIX datagram socket at PATH (what NOTIFY_SOCKET names; libsystemd's sd_notify sends
there from any process that has the variable) and appends every message it receives to OUT, one
line per assignment: "<CLOCK_REALTIME ns> <sender pid or -> <KEY=VALUE>". Runs until SIGTERM.

usage: e2e_faults_notify.py PATH OUT
"""
import os
import signal
import socket
import struct
import sys
import time

path, out = sys.argv[1], sys.argv[2]
if path.startswith("@"):
    path = "\0" + path[1:]  # an abstract socket, as sd_notify reads a leading '@'
elif os.path.exists(path):
    os.unlink(path)
sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
# Ask for the sender's credentials, so the file says which gantryd instance sent what.
sock.setsockopt(socket.SOL_SOCKET, socket.SO_PASSCRED, 1)
sock.bind(path)
if not path.startswith("\0"):
    os.chmod(path, 0o666)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
with open(out, "a", buffering=1) as f:
    f.write(f"{time.time_ns()} - LISTENING={sys.argv[1]}\n")
    while True:
        data, anc, _, _ = sock.recvmsg(4096, socket.CMSG_SPACE(12))
        stamp = time.time_ns()
        pid = "-"
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == socket.SCM_CREDENTIALS and len(payload) >= 4:
                pid = str(struct.unpack("i", payload[:4])[0])
        for line in data.decode("utf-8", "replace").splitlines():
            if line:
                f.write(f"{stamp} {pid} {line}\n")
