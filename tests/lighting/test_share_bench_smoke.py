"""The skip-and-share bench keeps working end to end (N = 16; no timing is asserted)."""

from __future__ import annotations

import pytest

from bench import share_bench


@pytest.mark.slow  # renders a DamagedHelmet and a chain per row
def test_share_table_has_its_rows() -> None:
    lines = share_bench.run(quick=True, sizes=(16,), repeat=1).splitlines()
    rows = [line.split("  ") for line in lines[2:6]]
    labels = [[c.strip() for c in r if c.strip()][:3] for r in rows]
    assert labels == [
        ["bench scene", "first probe", "16"],
        ["bench scene", "second probe", "16"],
        ["bench scene", "grid of 8", "16"],
        ["DamagedHelmet", "unlit glTF", "16"],
    ]
    assert all(float(line.split()[-3]) > 0 for line in lines[2:6])
