"""Joins thin Mach-O files into one universal ("fat") file, as Apple's lipo -create does.

usage: macho_fat.py OUT THIN...

The Zig toolchain builds one architecture per run and ships no lipo; the fat format is a
big-endian header (magic 0xCAFEBABE, the number of slices) and one record per slice (CPU
type and subtype, offset, size, alignment as a power of two), each slice starting on a
2^14-byte boundary (the arm64 page size, also valid for x86_64).
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

FAT_MAGIC = 0xCAFEBABE
MH_MAGIC_64 = 0xFEEDFACF
ALIGN = 14


def thin_cpu(data: bytes) -> tuple[int, int]:
    """(cputype, cpusubtype) of a 64-bit little-endian Mach-O file."""
    magic, cputype, cpusubtype = struct.unpack_from("<Iii", data)
    if magic != MH_MAGIC_64:
        raise ValueError("not a 64-bit little-endian Mach-O file")
    return cputype, cpusubtype


def fat(slices: list[bytes]) -> bytes:
    cpus = [thin_cpu(s) for s in slices]
    if len(set(c[0] for c in cpus)) != len(cpus):
        raise ValueError("two slices of the same CPU type")
    header = struct.pack(">II", FAT_MAGIC, len(slices))
    offset = 1 << ALIGN
    records, body = [], bytearray()
    for (cputype, cpusubtype), data in zip(cpus, slices, strict=True):
        records.append(struct.pack(">iiIII", cputype, cpusubtype & 0x00FFFFFF, offset,
                                   len(data), ALIGN))
        body += data
        pad = -len(data) % (1 << ALIGN)
        body += b"\0" * pad
        offset += len(data) + pad
    head = header + b"".join(records)
    return head + b"\0" * ((1 << ALIGN) - len(head)) + bytes(body)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: macho_fat.py OUT THIN...", file=sys.stderr)
        return 2
    out = Path(argv[0])
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(fat([Path(p).read_bytes() for p in argv[1:]]))
    tmp.replace(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
