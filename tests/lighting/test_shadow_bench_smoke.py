"""The shadow bench keeps working end to end (small sizes; no timing is asserted)."""

from __future__ import annotations

from bench import shadow_bench


def test_shadow_table_has_a_row_per_size_and_count() -> None:
    lines = shadow_bench.run(quick=True, sizes=(16,), sky_size=16).splitlines()
    rows = [line.split() for line in lines[2:4]]
    assert [(r[0], r[1], r[2]) for r in rows] == [
        ("directional", "16", "1"),
        ("directional", "16", "4"),
    ]
    assert all(float(r[5]) > 0 for r in rows)
    assert lines[4].startswith("goal:") is False  # the goal is about N=256 only


def test_sky_table_has_a_row_per_bounce_count() -> None:
    lines = shadow_bench.sky_table(16, 1)
    rows = [line.split() for line in lines[2:6]]
    assert [(r[0], r[1], r[2]) for r in rows] == [("bounces", str(b), "16") for b in range(4)]
    assert all(float(r[3]) > 0 and float(r[5]) > 0 and float(r[7]) > 0 for r in rows)
