"""`python -m bench --only three` must keep working: one shared asset at a small size, both
sides (three.js in Chromium, the service over HTTP), every cell filled (no timing is
asserted)."""

from __future__ import annotations

import re

import pytest

from bench import three_bench


@pytest.mark.slow
def test_three_peer_bench_fills_a_row_and_the_means() -> None:
    table = three_bench.run(quick=True, names=["BoxVertexColors"], size=16)
    rows = [line for line in table.splitlines() if line.startswith("| BoxVertexColors |")]
    assert len(rows) == 1, table
    cells = [c.strip() for c in rows[0].strip("|").split("|")[1:]]
    assert len(cells) == 6 and all(float(c) > 0 for c in cells), table
    assert re.search(r"plain / three\.js \d+\.\d+ .* defaults / three\.js \d+\.\d+", table)
