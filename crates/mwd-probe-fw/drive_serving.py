#!/usr/bin/env python3
"""Boots the serving image in QEMU with UART0 on a pseudo-terminal and drives its
deepest paths over the link, as a host would: stream raw samples and surveys, upload
each calibration blob in chunks (committed with the commissioning flag: the
fixtures are fitted for other probes than the image's serial), read it back. Prints
the firmware's semihosting lines (among them its stack high-water mark after each
calibration commit and read-back) and exits non-zero when the firmware does not
answer as it should.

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

PROTOCOL_VERSION = 4
# Request variants (mwd_hal::link module docs).
GET_CALIBRATION, BEGIN_CALIBRATION, START_STREAM, STOP_STREAM = 2, 3, 4, 5
CALIBRATION_CHUNK, COMMIT_CALIBRATION = 8, 9
RAW_AND_SURVEY = 2  # StreamKind
# Response variants.
ACK, NACK, RAW, SURVEY, CALIBRATION = 2, 3, 4, 5, 6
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


def frame(message):
    body = bytes([PROTOCOL_VERSION]) + message
    body += zlib.crc32(body).to_bytes(4, "little")
    return b"\0" + cobs_encode(body) + b"\0"


class Link:
    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd)
        self.pending = bytearray()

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
    if link.request(bytes([COMMIT_CALIBRATION, 1])) != bytes([ACK, COMMIT_CALIBRATION]):
        return "the commit was not acknowledged"
    return None


def download(link):
    """The loaded blob, read back a chunk at a time, or None."""
    out = b""
    while True:
        m = link.request(bytes([GET_CALIBRATION]) + varint(len(out)))
        if not m or m[0] != CALIBRATION:
            return None
        # total, offset (varints), then the byte string (varint length).
        i, vals = 1, []
        for _ in range(3):
            n, shift = 0, 0
            while True:
                b = m[i]
                i += 1
                n |= (b & 0x7F) << shift
                shift += 7
                if b < 0x80:
                    break
            vals.append(n)
        total, offset, length = vals
        if offset != len(out):
            return None
        out += m[i : i + length]
        if len(out) >= total or length == 0:
            return out


def main():
    elf, blobs = sys.argv[1], [open(p, "rb").read() for p in sys.argv[2:]]
    qemu = subprocess.Popen(
        ["qemu-system-arm", "-machine", "mps2-an386", "-display", "none", "-monitor", "none",
         "-semihosting-config", "enable=on,target=native", "-serial", "pty", "-kernel", elf],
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
        link.request(bytes([STOP_STREAM]))
        # The firmware prints its high-water mark after each commit and read-back.
        until = time.monotonic() + 10
        while time.monotonic() < until:
            marks = [l for l in lines if l.startswith("serving stack_high_water_bytes=")]
            if len(marks) >= 2 * len(blobs):
                break
            time.sleep(0.05)
        else:
            fail.append("no stack high-water mark after the calibration requests")
        sizes = ", ".join(str(len(b)) for b in blobs)
        print(f"drive_serving: {streamed} streamed frames, blobs of {sizes} bytes uploaded in chunks and read back")
        for l in lines:
            print(l.rstrip())
        if fail:
            sys.exit("drive_serving.py: " + "; ".join(fail))
    finally:
        qemu.kill()
        qemu.wait()


if __name__ == "__main__":
    main()
