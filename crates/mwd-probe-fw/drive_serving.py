#!/usr/bin/env python3
"""Boots the serving image in QEMU with UART0 on a pseudo-terminal and drives its
deepest paths over the link, as a host would: stream raw samples and surveys, upload
each calibration blob in chunks (committed with the commissioning flag: the
fixtures are fitted for other probes than the image's serial), read it back, then
stream on for two more of the firmware's 200-sample reports (the last one's
period is all streaming, no upload). Prints the firmware's `Log`
frames as lines (its stack high-water mark after each calibration commit and
read-back and in every report, and each report's duty cycle: the SysTick ticks it
was awake and the ticks of the period) and exits non-zero when the firmware does
not answer as it should.

QEMU runs with `-icount shift=SHIFT,sleep=off` (SHIFT from the environment, 6 by
default): SysTick then counts instructions while the core runs (2^SHIFT ns each)
and virtual time jumps over the firmware's sleep to the next timer event, so the
awake ticks are the instructions the firmware ran and the period is the virtual
time of 200 samples, whatever the host machine is doing.

    python3 drive_serving.py ELF BLOB [BLOB...]

Standard library only. The frames are built here by hand from mwd_hal::link's
wire format (version byte, postcard message, CRC-32 LE, COBS, 0x00) and its table
of postcard variant indices.
"""

import os
import select
import subprocess
import sys
import threading
import time
import tty
import zlib

PROTOCOL_VERSION = 6
# Request variants (mwd_hal::link module docs).
GET_CALIBRATION, BEGIN_CALIBRATION, START_STREAM, STOP_STREAM = 2, 3, 4, 5
CALIBRATION_CHUNK, COMMIT_CALIBRATION = 8, 9
RAW_AND_SURVEY = 2  # StreamKind
# Response variants.
ACK, NACK, RAW, SURVEY, CALIBRATION, LOG = 2, 3, 4, 5, 6, 9
# LogMsg variants, and the serving image's board codes (src/board/mod.rs, log_code).
STACK_HIGH_WATER, DUTY_CYCLE, BOARD = 3, 4, 5
AWAKE_TICKS, PERIOD_TICKS, DRDY_BACKLOG = 1, 2, 3
LINK_CHUNK = 128


def varint(n):
    out = bytearray()
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += bytes([255]) + block
                block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)


def cobs_decode(data):
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            return None
        out += data[i + 1 : i + code]
        i += code
        if code < 255 and i < len(data):
            out.append(0)
    return bytes(out)


def varints(data, i, count):
    """`count` varints from data[i:], and the index after them."""
    vals = []
    for _ in range(count):
        n, shift = 0, 0
        while True:
            b = data[i]
            i += 1
            n |= (b & 0x7F) << shift
            shift += 7
            if b < 0x80:
                break
        vals.append(n)
    return vals, i


def log_line(m):
    """A Log frame's message as a line (None for one this script does not read)."""
    try:
        if m[1] == STACK_HIGH_WATER:
            return f"serving stack_high_water_bytes={varints(m, 2, 1)[0][0]}"
        if m[1] == DUTY_CYCLE:
            return f"serving busy_per_mille={varints(m, 2, 1)[0][0]}"
        if m[1] == BOARD:
            (code, value), _ = varints(m, 2, 2)
            name = {AWAKE_TICKS: "awake_ticks", PERIOD_TICKS: "period_ticks",
                    DRDY_BACKLOG: "drdy_backlog"}.get(code, f"board_{code}")
            return f"serving {name}={value}"
    except IndexError:
        return None
    return None


def frame(message):
    body = bytes([PROTOCOL_VERSION]) + message
    body += zlib.crc32(body).to_bytes(4, "little")
    return b"\0" + cobs_encode(body) + b"\0"


class Link:
    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd)
        self.pending = bytearray()
        self.logs = []

    def send(self, message):
        os.write(self.fd, frame(message))

    def receive(self, until):
        """The next good message's postcard bytes, or None at the deadline."""
        while time.monotonic() < until:
            if 0 in self.pending:
                i = self.pending.index(0)
                raw, self.pending = bytes(self.pending[:i]), self.pending[i + 1 :]
                body = cobs_decode(raw) if raw else None
                if (
                    body
                    and len(body) >= 5
                    and zlib.crc32(body[:-4]) == int.from_bytes(body[-4:], "little")
                    and body[0] == PROTOCOL_VERSION
                ):
                    if body[1] == LOG:
                        line = log_line(body[1:-4])
                        if line:
                            self.logs.append(line)
                        continue
                    return body[1:-4]
                continue
            r, _, _ = select.select([self.fd], [], [], 0.1)
            if r:
                self.pending += os.read(self.fd, 4096)
        return None

    def request(self, message, timeout=5.0):
        """Sends `message`; returns the first answer that is not a streamed one."""
        self.send(message)
        until = time.monotonic() + timeout
        while True:
            m = self.receive(until)
            if m is None or m[0] not in (RAW, SURVEY):
                return m


def upload(link, blob):
    """Begin, chunks, commit (commissioning); None when acknowledged, else why not."""
    if link.request(bytes([BEGIN_CALIBRATION]) + varint(len(blob))) != bytes([ACK, BEGIN_CALIBRATION]):
        return "BeginCalibration not acknowledged"
    for offset in range(0, len(blob), LINK_CHUNK):
        chunk = blob[offset : offset + LINK_CHUNK]
        msg = bytes([CALIBRATION_CHUNK]) + varint(offset) + varint(len(chunk)) + chunk
        if link.request(msg) != bytes([ACK, CALIBRATION_CHUNK]):
            return f"the chunk at {offset} was not acknowledged"
    # commission = true, upload_time = the host's Unix time (a varint).
    commit = bytes([COMMIT_CALIBRATION, 1]) + varint(int(time.time()))
    answer = link.request(commit)
    if answer != bytes([ACK, COMMIT_CALIBRATION]):
        return f"the commit was not acknowledged (answer {answer.hex() if answer else None})"
    return None


def download(link):
    """The loaded blob, read back a chunk at a time, or None."""
    out = b""
    while True:
        m = link.request(bytes([GET_CALIBRATION]) + varint(len(out)))
        if not m or m[0] != CALIBRATION:
            return None
        # total, offset (varints), then the byte string (varint length).
        (total, offset, length), i = varints(m, 1, 3)
        if offset != len(out):
            return None
        out += m[i : i + length]
        if len(out) >= total or length == 0:
            return out


def main():
    elf, blobs = sys.argv[1], [open(p, "rb").read() for p in sys.argv[2:]]
    shift = int(os.environ.get("SHIFT", "6"))
    # No semihosting: the serving image has none to use. MACHINE: the QEMU
    # board the image was built for (mps2-an386, or netduinoplus2).
    qemu = subprocess.Popen(
        ["qemu-system-arm", "-machine", os.environ.get("MACHINE", "mps2-an386"), "-display", "none", "-monitor", "none",
         "-icount", f"shift={shift},sleep=off", "-serial", "pty", "-kernel", elf],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, pty = [], None
    try:
        for line in qemu.stdout:
            if "redirected to " in line:
                pty = line.split("redirected to ")[1].split()[0]
                break
        if pty is None:
            sys.exit("drive_serving.py: QEMU did not report its serial pty")
        def collect():
            for l in qemu.stdout:
                lines.append(l)

        threading.Thread(target=collect, daemon=True).start()
        link = Link(pty)
        fail = []
        # The first requests may be lost while QEMU's pty backend has not yet
        # seen the host (it looks about once a second): an idempotent request
        # until it is answered.
        for _ in range(5):
            if link.request(bytes([STOP_STREAM]), timeout=2.0) == bytes([ACK, STOP_STREAM]):
                break
        if link.request(bytes([START_STREAM, RAW_AND_SURVEY, 1])) != bytes([ACK, START_STREAM]):
            fail.append("StartStream not acknowledged")
        # Half a second of streaming: raw and survey frames encoded and sent.
        streamed, until = 0, time.monotonic() + 0.5
        while link.receive(until) is not None:
            streamed += 1
        if streamed < 4:
            fail.append(f"only {streamed} streamed frames in 0.5 s")
        for blob in blobs:
            why = upload(link, blob)
            if why:
                fail.append(f"the {len(blob)}-byte blob: {why}")
            elif download(link) != blob:
                fail.append(f"the {len(blob)}-byte blob did not read back identically")
        # Its high-water mark after each commit and read-back came as Log frames.
        # Then two more 200-sample reports while streaming: the second's period
        # began after the last upload, so its duty cycle is streaming's alone.
        uploaded = len([l for l in link.logs if l.startswith("serving period_ticks=")])
        until = time.monotonic() + 60
        while time.monotonic() < until:
            link.receive(time.monotonic() + 0.2)
            marks = [l for l in link.logs if l.startswith("serving stack_high_water_bytes=")]
            periods = [l for l in link.logs if l.startswith("serving period_ticks=")]
            if len(marks) >= 2 * len(blobs) and len(periods) >= uploaded + 2:
                break
        else:
            fail.append("no stack high-water mark after the calibration requests, or no two reports after them")
        link.request(bytes([STOP_STREAM]))
        sizes = ", ".join(str(len(b)) for b in blobs)
        print(f"drive_serving: {streamed} streamed frames, blobs of {sizes} bytes uploaded in chunks and read back")
        for l in link.logs:
            print(l)
        for l in lines:
            print(l.rstrip())
        if fail:
            sys.exit("drive_serving.py: " + "; ".join(fail))
    finally:
        qemu.kill()
        qemu.wait()


if __name__ == "__main__":
    main()
