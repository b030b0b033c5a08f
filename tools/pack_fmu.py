"""Packs a directory into an FMU (a zip archive) that is the same bytes on every build.

usage: pack_fmu.py OUT.fmu DIR NAME... (files or directories of DIR, packed recursively)

Entries are sorted by name, every time stamp is SOURCE_DATE_EPOCH (the commit time, set by
the Makefile; 1980-01-01 when unset), permissions are 0644 and the compression is fixed, so
that two builds of one commit give bit-identical FMUs.  The archive is written next to OUT
and renamed, so an interrupted build leaves no half-written FMU.
"""

from __future__ import annotations

import os
import sys
import time
import zipfile
from pathlib import Path

ZIP_EPOCH = 315532800  # 1980-01-01T00:00:00Z, the earliest time a zip entry can carry


def zip_date() -> tuple[int, int, int, int, int, int]:
    """The entries' time stamp: SOURCE_DATE_EPOCH in UTC (zip has 2-second resolution)."""
    epoch = max(int(os.environ.get("SOURCE_DATE_EPOCH", ZIP_EPOCH)), ZIP_EPOCH)
    t = time.gmtime(epoch)
    return (t.tm_year, t.tm_mon, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec - t.tm_sec % 2)


def files_of(root: Path, names: list[str]) -> list[str]:
    """The archive names of every file below the given names of root, sorted."""
    out = []
    for name in names:
        path = root / name
        if path.is_dir():
            out += [p.relative_to(root).as_posix() for p in path.rglob("*") if p.is_file()]
        elif path.is_file():
            out.append(name)
        else:
            raise FileNotFoundError(f"{path} does not exist")
    return sorted(out)


def pack(out: Path, root: Path, names: list[str]) -> None:
    date = zip_date()
    tmp = out.with_name(out.name + ".tmp")
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(tmp, "w") as zf:
        for name in files_of(root, names):
            info = zipfile.ZipInfo(name, date_time=date)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # Unix, so that the permissions below are read
            info.external_attr = 0o100644 << 16
            zf.writestr(info, (root / name).read_bytes(), compresslevel=9)
    tmp.replace(out)


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    pack(Path(argv[0]), Path(argv[1]), argv[2:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
