"""OUTDIR: the batch's files and manifest.json side by side, as the archive holds them.

Both `cubeprobe batch --server` (unpacking the archive) and `--local` (writing renders)
go through here, so the two layouts cannot drift apart.
"""

from __future__ import annotations

import os
import re
import zipfile
from pathlib import Path

# Member names the server writes (manifest.member_name and manifest.json): nothing else is
# extracted, so an archive can never write outside OUTDIR.
_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")


def write_file(outdir: Path, name: str, data: bytes) -> Path:
    """Write atomically (a reader never sees half a probe)."""
    if not _SAFE.fullmatch(name):
        raise ValueError(f"refusing to write {name!r}: not a plain file name")
    path = outdir / name
    tmp = outdir / f".{name}.tmp"
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def unpack(archive: Path, outdir: Path) -> list[str]:
    """Extract the archive's members into OUTDIR; returns their names."""
    outdir.mkdir(parents=True, exist_ok=True)
    names = []
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():
            write_file(outdir, info.filename, zf.read(info))
            names.append(info.filename)
    return names
