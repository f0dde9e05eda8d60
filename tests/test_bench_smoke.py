"""`make bench` must keep working: its render table and breakdown run end to end (small
sizes, no timing is asserted)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from bench import render_bench, report
from bench.__main__ import SECTIONS
from renderer.render.face_render import get_renderer
from renderer.render.geometry import build_geometry
from renderer.validate import validate_request


def test_render_table_has_a_row_per_size_with_every_column() -> None:
    table = render_bench.run(quick=True, sizes=(16, 32)).splitlines()
    rows = {line.split()[0]: line.split() for line in table[2:4]}
    assert set(rows) == {"16", "32"}
    for cells in rows.values():
        assert len(cells) == 11 and all(float(c) >= 0 for c in cells)


def test_breakdown_builds_the_bench_scene_up_to_itself() -> None:
    renderer = get_renderer()
    req = validate_request(
        {"position": [0, 1.5, 0], "size": 16, "scene": render_bench.bench_scene()}
    )
    geometry = build_geometry(req.scene, req.position, req.near)
    floors = render_bench.Floors(renderer.ctx, geometry.positions(), geometry.indices)
    try:
        lines = render_bench.breakdown(renderer, floors, 16, repeat=1)
    finally:
        floors.release()
    names = [line[:34].strip() for line in lines[1:]]
    assert names[0] == "floor 2" and names[-1] == "+ point light (bench scene)"
    assert render_bench.breakdown_scenes()[-1][1] == render_bench.bench_scene()


def test_dds_table_has_both_pixels_per_size() -> None:
    from bench import engines_bench

    table = engines_bench.run(quick=True, sizes=(8,)).splitlines()
    assert [row.split()[:2] for row in table[1:]] == [["8", "rgba8"], ["8", "rgba16f"]]
    assert all(float(c) >= 0 for row in table[1:] for c in row.split()[2:])


def test_bcn_table_has_both_pixels_per_scene() -> None:
    from bench import bcn_bench

    table = bcn_bench.run(sizes=(8,)).splitlines()
    assert [row.split()[0] for row in table[1:]] == [
        s for s in ("sky", "lit", "hdr-image", "helmet") for _ in (0, 1)
    ]
    assert [row.split()[2] for row in table[1:]] == ["bc7", "bc6h"] * 4


def test_ibl_tables_run() -> None:
    from bench import ibl_bench

    lines = ibl_bench.cost_table((16,), repeat=1)
    assert len(lines) == 2 and len(lines[1].split()) == 10  # with chain/render
    assert any("worst error" in line for line in ibl_bench.error_table(16, repeat=1))


def test_every_bench_section_has_its_block_in_the_manual() -> None:
    page = report.BENCH_PAGE.read_text()
    for _, module in SECTIONS:
        begin, end = report.markers(report.section_name(module))
        assert page.count(begin) == 1 and page.count(end) == 1, module
        assert page.index(begin) < page.index(end), module


def test_write_docs_replaces_only_its_block_and_says_how_it_was_made(tmp_path: Path) -> None:
    page = tmp_path / "bench.md"
    ktx_begin, ktx_end = report.markers("engines")
    other_begin, other_end = report.markers("render")
    page.write_text(
        f"# Bench\n\n{other_begin}\nkept\n{other_end}\n\n{ktx_begin}\nold table\n{ktx_end}\ntail\n"
    )
    report.write_section(
        "bench.engines_bench",
        "python -m bench --only engines --write-docs",
        "N  dds\n8  0.1\n",
        (1.0, 2.0, 3.0),
        page=page,
    )
    text = page.read_text()
    assert "old table" not in text and "kept" in text and text.endswith("tail\n")
    block = text[text.index(ktx_begin) : text.index(ktx_end)]
    assert "Command: `python -m bench --only engines --write-docs`" in block
    assert re.search(r"Date: \d{4}-\d\d-\d\d \d\d:\d\d UTC; commit [0-9a-f]{12}", block)
    cores = f"{os.cpu_count()} cores"
    assert report.cpu_model() in block and cores in block
    assert f"GL_RENDERER {report.gl_renderer()}" in block
    assert "Load average (1, 5, 15 min): 1.00, 2.00, 3.00 before" in block
    assert "```text\nN  dds\n8  0.1\n```" in block
    busy = report.load_line(2, (3.0, 2.0, 1.0), (0.5, 0.5, 0.5))
    assert busy.endswith("compare the ratios within a table, not the milliseconds")
    assert report.load_line(2, (0.2, 0.1, 0.1), (1.0, 0.5, 0.5)).endswith("mostly free")
    with pytest.raises(KeyError, match="no block for 'shadow'"):
        report.write_section("bench.shadow_bench", "x", "t", (0.0, 0.0, 0.0), page=page)


def test_lighting_reference_rows_run_end_to_end() -> None:
    """`python -m bench --only lighting-ref`: a direct row and the path rows of a scene with
    a sky (tiny sizes; the figures are the bench's, not asserted here)."""
    from bench import lighting_reference
    from tests.reference.scenes import spheres_on_plane

    (row,) = lighting_reference.direct_rows((8,), {"spheres": spheres_on_plane()})
    assert row.split()[:3] == ["spheres", "direct", "8"]
    rows, ratios = lighting_reference.path_rows("spheres", spheres_on_plane(), 4, 2, n=8)
    assert [r[24:30].strip() for r in rows] == ["sky", "term", "bounce"]
    assert ratios.startswith("spheres: ")  # 4 texels may not reach every surface
