"""`python -m bench --only three` must keep working: one shared asset at a small size, both
sides (three.js in Chromium, the service over HTTP), every cell filled (no timing is
asserted). Run on the browser tests' shared Chromium and server, not ones of its own."""

from __future__ import annotations

import re
from typing import Any

import pytest

from bench import three_bench

from .conftest import Server


@pytest.mark.slow
def test_three_peer_bench_fills_a_row_and_the_means(browser: Any, server: Server) -> None:
    table = three_bench.table(browser, server.url, quick=True, names=["BoxVertexColors"], size=16)
    rows = [line for line in table.splitlines() if line.startswith("| BoxVertexColors |")]
    assert len(rows) == 1, table
    cells = [c.strip() for c in rows[0].strip("|").split("|")[1:]]
    assert len(cells) == 6 and all(float(c) > 0 for c in cells), table
    assert re.search(r"plain / three\.js \d+\.\d+ .* defaults / three\.js \d+\.\d+", table)
