"""The streamed ZIP: readable by zipfile and unzip, real CRCs and sizes in every local
header (no data descriptors), the same bytes for the same members, Zip64 when needed."""

from __future__ import annotations

import io
import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import pytest

from app.batches.outdir import unpack
from app.batches.zipstream import ZipStream

MEMBERS = [("00000-a.png", os.urandom(3000)), ("00001.ktx2", b""), ("manifest.json", b"{}\n")]


def _build(members: list[tuple[str, bytes]]) -> bytes:
    zs = ZipStream()
    parts = [chunk for name, data in members for chunk in zs.add(name, data)]
    return b"".join(parts + list(zs.finish()))


def test_members_round_trip_with_real_local_headers() -> None:
    blob = _build(MEMBERS)
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        assert zf.testzip() is None
        assert [(i.filename, zf.read(i)) for i in zf.infolist()] == MEMBERS
        for info in zf.infolist():
            assert info.compress_type == zipfile.ZIP_STORED and not info.flag_bits & 0x08
            sig, _, flags, _, _, _, crc, size = struct.unpack_from(
                "<IHHHHHII", blob, info.header_offset
            )
            assert sig == 0x04034B50 and not flags & 0x08
            assert (crc, size) == (info.CRC, info.compress_size)
    assert _build(MEMBERS) == blob  # deterministic


def test_unzip_accepts_it(tmp_path: Path) -> None:
    # test-system-packages.txt installs unzip; a missing one is a failure, not a skip.
    assert shutil.which("unzip"), "unzip is needed (test-system-packages.txt)"
    path = tmp_path / "a.zip"
    path.write_bytes(_build(MEMBERS))
    run = subprocess.run(["unzip", "-t", str(path)], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stdout + run.stderr
    out = tmp_path / "out"
    run = subprocess.run(
        ["unzip", "-q", str(path), "-d", str(out)], capture_output=True, text=True, timeout=30
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert sorted((p.name, p.read_bytes()) for p in out.iterdir()) == sorted(MEMBERS)


def test_zip64_records_when_offsets_need_them(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(zipfile, "ZIP64_LIMIT", 2000)  # as if the archive were over 4 GiB
    blob = _build(MEMBERS)
    assert b"PK\x06\x06" in blob  # the Zip64 end of central directory record
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        assert [zf.read(n) for n in zf.namelist()] == [d for _, d in MEMBERS]


def test_unpack_refuses_paths(tmp_path: Path) -> None:
    evil = tmp_path / "evil.zip"
    with zipfile.ZipFile(evil, "w") as zf:
        zf.writestr("../outside.png", b"x")
    with pytest.raises(ValueError, match="not a plain file name"):
        unpack(evil, tmp_path / "out")
    assert not (tmp_path / "outside.png").exists()
