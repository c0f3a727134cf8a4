#!/usr/bin/env python3
"""Writes the binary seeds of the fuzz corpora from the repository's golden recording
(tests/data/tabletop_replan_gstar.mcap): for fuzz_dds_sample, the first message of each recorded type as
a DDS sample (the type's index byte, then the encapsulation, envelope and message, which is what a
recorded message holds); for fuzz_mcap, a small unchunked recording (header, three channels and their
schemas, two messages a channel, data end, footer). Needs the `zstd` program; run once by hand when the schemas or
the recording change:  python3 tests/fuzz/make_seeds.py BUILD_DIR"""
import pathlib
import re
import struct
import subprocess
import sys
import zlib

root = pathlib.Path(__file__).resolve().parents[2]
MAGIC = b"\x89MCAP0\r\n"


def records(data):
    pos = 0
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        yield op, data[pos + 9:pos + 9 + length]
        pos += 9 + length


def string(body, pos):
    (n,) = struct.unpack_from("<I", body, pos)
    return body[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def record(op, body):
    return struct.pack("<BQ", op, len(body)) + body


def main():
    build = pathlib.Path(sys.argv[1])
    order = re.findall(r'\{"(sgflow\.[A-Za-z0-9_.]+)", 0x', (build / "generated/engine/idl_schemas.cpp").read_text())
    golden = (root / "tests/data/tabletop_replan_gstar.mcap").read_bytes()
    top = golden[len(MAGIC):]
    flat = []  # every record, chunks opened
    for op, body in records(top):
        if op == 0x06:
            pos = 8 + 8 + 8 + 4
            compression, pos = string(body, pos)
            (size,) = struct.unpack_from("<Q", body, pos)
            data = body[pos + 8:pos + 8 + size]
            if compression == "zstd":
                data = subprocess.run(["zstd", "-d", "-c"], input=data, capture_output=True, check=True).stdout
            flat += list(records(data))
        else:
            flat.append((op, body))
    header = next(body for op, body in flat if op == 0x01)
    schemas = {struct.unpack_from("<H", b)[0]: b for op, b in flat if op == 0x03}
    channels = {}
    for op, body in flat:
        if op == 0x04:
            cid, sid = struct.unpack_from("<HH", body)
            channels[cid] = (sid, body)
    types = {}
    for cid, (sid, body) in channels.items():
        m = re.search(rb"sgflow\.type\x00*[\x00-\xff]{4}?(sgflow\.[A-Za-z0-9_.]+)", body)
        types[cid] = m.group(1).decode() if m else None
    dds = root / "tests/fuzz/corpus/fuzz_dds_sample"
    mcap = root / "tests/fuzz/corpus/fuzz_mcap"
    dds.mkdir(parents=True, exist_ok=True)
    mcap.mkdir(parents=True, exist_ok=True)
    seen_types = set()
    kept = {}
    # The small file keeps the three channels with the shortest schemas (the IDL text is most of a file).
    small = sorted(channels, key=lambda cid: len(schemas.get(channels[cid][0], b"")))[:3]
    out = MAGIC + record(0x01, header)
    for sid in sorted({channels[cid][0] for cid in small}):
        out += record(0x03, schemas[sid])
    for cid in small:
        out += record(0x04, channels[cid][1])
    for op, body in flat:
        if op != 0x05:
            continue
        (cid,) = struct.unpack_from("<H", body)
        data = body[2 + 4 + 8 + 8:]
        if cid in small and kept.get(cid, 0) < 2 and len(data) < 4096:
            kept[cid] = kept.get(cid, 0) + 1
            out += record(0x05, body)
        t = types.get(cid)
        if t in order and t not in seen_types:
            seen_types.add(t)
            (dds / (t.replace("sgflow.", "").replace(".", "_") + ".bin")).write_bytes(bytes([order.index(t)]) + data)
    end = record(0x0F, struct.pack("<I", 0)) + record(0x02, struct.pack("<QQI", 0, 0, 0)) + MAGIC
    (mcap / "small_unchunked.mcap").write_bytes(out + end)
    # The same records in one zstd chunk (with its CRC), as the recorder writes them.
    head = MAGIC + record(0x01, header)
    inner = out[len(head):]
    packed = subprocess.run(["zstd", "-19", "-c"], input=inner, capture_output=True, check=True).stdout
    chunk = struct.pack("<QQQI", 0, 0, len(inner), zlib.crc32(inner)) + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(packed)) + packed
    (mcap / "small_zstd_chunk.mcap").write_bytes(head + record(0x06, chunk) + end)
    out += end
    print(f"{len(seen_types)} DDS samples, small_unchunked.mcap of {len(out)} bytes")


if __name__ == "__main__":
    main()
