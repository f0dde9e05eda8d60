"""`make bench` must keep working: its render table and breakdown run end to end (small
sizes, no timing is asserted)."""

from __future__ import annotations

from bench import render_bench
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


def test_ibl_tables_run() -> None:
    from bench import ibl_bench

    lines = ibl_bench.cost_table((16,), repeat=1)
    assert len(lines) == 2 and len(lines[1].split()) == 10  # with chain/render
    assert any("worst error" in line for line in ibl_bench.error_table(16, repeat=1))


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
