#!/usr/bin/python3
"""Host-side console client for Magpie over a serial port or pty (python3-serial) or over CAN
(python3-can).

  magpie_console.py PORT                         interactive: type lines, see replies and '# ' events
  magpie_console.py PORT -c 'status' ...         send each command, print its reply, exit 0 if all ok
  magpie_console.py --can slcan:/dev/pts/N -c .. the same over CAN through an SLCAN adapter (or the
                                                 robot's own, `magpie run --console slcan`)
  magpie_console.py --can socketcan:can0 -c ..   the same over a SocketCAN interface
  magpie_console.py --spawn BINARY [--via pty|slcan] -c ...
                                                 start `BINARY run --console pty|slcan`, talk to it, stop it

Every command gets exactly one final line (`[seq] ok ...` or `[seq] error:<code> ...`); the
client tags each line with a sequence number and waits for that tag. Over CAN the console's
bytes travel in frames (tools/can/magpie.dbc): the host's on 0x7E0, 1-8 per frame, the robot's
on 0x7E8; an empty frame on 0x7E0 says a client joined, and the robot answers with its banner.
"""
import argparse
import re
import subprocess
import sys
import time

FINAL = re.compile(rb"^\[(\d+)\] (ok|error:\d+)")
CAN_FROM_HOST = 0x7E0
CAN_TO_HOST = 0x7E8


class SerialLink:
    def __init__(self, port):
        import serial
        self.link = serial.Serial(port, 115200, timeout=0.05)

    def write(self, data):
        self.link.write(data)

    def read(self):
        return self.link.read(4096)

    def close(self):
        self.link.close()


class CanLink:
    """The console's byte stream in CAN frames; joins at once (the robot answers with its banner)."""

    def __init__(self, spec, bitrate):
        import can
        self.can = can
        interface, _, channel = spec.partition(":")
        kwargs = {"sleep_after_open": 0} if interface == "slcan" else {}
        self.bus = can.Bus(interface=interface, channel=channel, bitrate=bitrate, **kwargs)
        self._send(b"")

    def _send(self, chunk):
        self.bus.send(self.can.Message(arbitration_id=CAN_FROM_HOST, data=chunk, is_extended_id=False))

    def write(self, data):
        for i in range(0, len(data), 8):
            self._send(data[i:i + 8])

    def read(self):
        got = b""
        msg = self.bus.recv(timeout=0.05)
        while msg is not None:
            if msg.arbitration_id == CAN_TO_HOST and not msg.is_extended_id:
                got += bytes(msg.data)
            msg = self.bus.recv(timeout=0)
        return got

    def close(self):
        self.bus.shutdown()


def talk(link, commands, timeout):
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
            buf += link.read()
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                sys.stdout.write(line.decode(errors="replace") + "\n")
                m = FINAL.match(line)
                if m and int(m.group(1)) == seq:
                    done = True
                    failures += m.group(2) != b"ok"
    return 0 if failures == 0 else 1


def spawn(binary, via):
    """Starts the firmware with a pty or SLCAN console; returns (process, its pty)."""
    proc = subprocess.Popen([binary, "run", "--console", via, "--out", "magpie-console-out"], stdout=subprocess.PIPE)
    first = proc.stdout.readline().decode()
    m = re.match(r"# console %s (\S+)" % via, first)
    if not m:
        print("no %s console announced: %r" % (via, first), file=sys.stderr)
        proc.kill()
        return None, None
    return proc, m.group(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("port", nargs="?", help="serial device or pty slave")
    ap.add_argument("--can", help="INTERFACE:CHANNEL for python-can, e.g. slcan:/dev/ttyACM0 or socketcan:can0")
    ap.add_argument("--bitrate", type=int, default=500000, help="CAN bit rate (--can)")
    ap.add_argument("-c", "--command", action="append", default=[], help="command to send (repeatable)")
    ap.add_argument("--spawn", help="magpie binary to start and talk to")
    ap.add_argument("--via", choices=["pty", "slcan"], default="pty", help="console the spawned binary opens")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for each reply")
    args = ap.parse_args()
    proc = None
    port, can_spec = args.port, args.can
    if args.spawn:
        proc, pty = spawn(args.spawn, args.via)
        if proc is None:
            return 2
        if args.via == "slcan":
            can_spec = "slcan:" + pty
        else:
            port = pty
    if not port and not can_spec:
        ap.error("give PORT, --can or --spawn")
    try:
        link = CanLink(can_spec, args.bitrate) if can_spec else SerialLink(port)
        try:
            if args.command:
                return talk(link, args.command, args.timeout)
            for line in sys.stdin:
                link.write(line.encode())
                time.sleep(0.05)
                sys.stdout.write(link.read().decode(errors="replace"))
            return 0
        finally:
            link.close()
    finally:
        if proc:
            proc.terminate()
            proc.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
