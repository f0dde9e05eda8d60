"""The on-disk layout both file stores share: `objects/<name[:2]>/<name>` and a `tmp/`
for writes in progress, renamed into place when whole."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from .base import KEY_RE


def prepare(root: Path) -> None:
    """Create objects/ and tmp/; drop what a crash mid-write left in tmp/."""
    (root / "objects").mkdir(parents=True, exist_ok=True)
    tmp = root / "tmp"
    tmp.mkdir(exist_ok=True)
    for stale in tmp.iterdir():
        stale.unlink(missing_ok=True)


def stored(root: Path) -> Iterator[os.DirEntry[str]]:
    """The files under objects/ named by a well-formed key in their own folder: a stray
    file is not ours."""
    for sub in (root / "objects").iterdir():
        if not sub.is_dir():
            continue
        for entry in os.scandir(sub):
            if entry.is_file() and KEY_RE.fullmatch(entry.name) and entry.name[:2] == sub.name:
                yield entry
