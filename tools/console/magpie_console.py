#!/usr/bin/python3
"""Host-side console client for Magpie over a serial port or pty (python3-serial).

  magpie_console.py PORT                  interactive: type lines, see replies and '# ' events
  magpie_console.py PORT -c 'status' ...  send each command, print its reply, exit 0 if all ok
  magpie_console.py --spawn BINARY -c ... start `BINARY run --console pty`, talk to it, stop it

Every command gets exactly one final line (`[seq] ok ...` or `[seq] error:<code> ...`); the
client tags each line with a sequence number and waits for that tag.
"""
import argparse
import re
import subprocess
import sys
import time

import serial

FINAL = re.compile(rb"^\[(\d+)\] (ok|error:\d+)")


def talk(port, commands, timeout):
    link = serial.Serial(port, 115200, timeout=0.05)
    failures = 0
    buf = b""
    for seq, cmd in enumerate(commands, start=1):
        link.write(b"[%d] %s\n" % (seq, cmd.encode()))
        deadline = time.monotonic() + timeout
        done = False
        while not done:
            if time.monotonic() > deadline:
                print("timeout waiting for reply to %r" % cmd, file=sys.stderr)
                return 2
            buf += link.read(4096)
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                sys.stdout.write(line.decode(errors="replace") + "\n")
                m = FINAL.match(line)
                if m and int(m.group(1)) == seq:
                    done = True
                    failures += m.group(2) != b"ok"
    return 0 if failures == 0 else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("port", nargs="?", help="serial device or pty slave")
    ap.add_argument("-c", "--command", action="append", default=[], help="command to send (repeatable)")
    ap.add_argument("--spawn", help="magpie binary to start with --console pty")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for each reply")
    args = ap.parse_args()
    proc = None
    port = args.port
    if args.spawn:
        proc = subprocess.Popen([args.spawn, "run", "--console", "pty", "--out", "magpie-console-out"],
                                stdout=subprocess.PIPE)
        first = proc.stdout.readline().decode()
        m = re.match(r"# console pty (\S+)", first)
        if not m:
            print("no pty announced: %r" % first, file=sys.stderr)
            proc.kill()
            return 2
        port = m.group(1)
    if not port:
        ap.error("give PORT or --spawn")
    try:
        if args.command:
            return talk(port, args.command, args.timeout)
        link = serial.Serial(port, 115200, timeout=0.05)
        for line in sys.stdin:
            link.write(line.encode())
            time.sleep(0.05)
            sys.stdout.write(link.read(65536).decode(errors="replace"))
        return 0
    finally:
        if proc:
            proc.terminate()
            proc.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
