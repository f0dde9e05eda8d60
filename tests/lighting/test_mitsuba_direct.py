"""Issue 19: direct light and shadows against Mitsuba 3 (tests/reference). The service at
`bounces: 0, sky_light: 0` (rgba16f) against the noise-free reference (a ray per texel
centre, the delta lights evaluated with shadow rays and the BSDF's eval): within 0.1% mean
relative error over the lit texels off edges, and exactly 0 wherever the reference is in
shadow. Edge texels (within one texel of a silhouette, crease or shadow edge) are
measured separately, with a loose bound: a shadow map's filtered edge is a map texel wide.

Walls are 0.12 m boxes; of the zero-thickness variants (planes), the closed room and the
corridor pass and are tested; the window room and the thin wall still leak a sliver at
some face sizes (bench/lighting_reference.py measures them).
"""

from __future__ import annotations

import pytest

from tests.reference.compare import errors, service
from tests.reference.render import direct, path
from tests.reference.scenes import THICK, THIN

N = 24
SCENES = {**THICK, **{k: THIN[k] for k in ("closed-room-planes", "corridor-planes")}}
# Casters are dilated by 2 map texels against leaks (docs/lighting.md, "Shadow bias"), so a
# shadow edge moves out by 2 map texels. The corridor's spot map spans the whole leg: at
# the default 1024 that reaches past the one-texel edge band of N = 24 faces (0.196% there,
# 0.018% at 2048); the 0.1% promise is checked at 2048, the default size pinned below.
MAP_SIZE = {"corridor": 2048, "corridor-planes": 2048}


@pytest.mark.parametrize("name", list(SCENES))
def test_direct_light_matches_mitsuba(name: str) -> None:
    req = SCENES[name]().request(N)
    if name in MAP_SIZE:
        req["scene"]["shadow_map_size"] = MAP_SIZE[name]
    ref = direct(req, N)
    ours, _ = service(req)
    e = errors(ours, ref.rgb, ref.hit, ref.edge)
    print(f"{name}: {e.row()}")
    assert e.texels > 50, "the scene must show lit geometry"
    assert e.mre < 1e-3, f"mean relative error {100 * e.mre:.3f}% over {e.texels} texels"
    assert e.dark_max == 0.0, f"a shadowed texel reads {e.dark_max} ({e.leaks} over 1/255)"
    assert ref.shadowed.any(), "every scene has texels in shadow"
    assert e.mre_edge < 0.5, f"edge texels: {100 * e.mre_edge:.1f}%"


@pytest.mark.parametrize("name", sorted(MAP_SIZE))
def test_the_corridor_at_the_default_map_size_stays_within_its_dilated_edge(name: str) -> None:
    """At the default 1024 the dilated spot-light shadow edge costs the corridor 0.2% (the
    measured figure: 0.196%); nothing else moves: shadowed texels stay exactly 0."""
    req = SCENES[name]().request(N)
    ref = direct(req, N)
    ours, _ = service(req)
    e = errors(ours, ref.rgb, ref.hit, ref.edge)
    print(f"{name} at 1024: {e.row()}")
    assert e.mre < 3e-3, f"mean relative error {100 * e.mre:.3f}% over {e.texels} texels"
    assert e.dark_max == 0.0, f"a shadowed texel reads {e.dark_max} ({e.leaks} over 1/255)"


@pytest.mark.parametrize("name", ["cornell", "spheres"])
def test_direct_reference_is_mitsubas_own_path_tracer(name: str) -> None:
    """The reference's own light evaluation (direct.py) equals Mitsuba's point and
    directional emitters through its path integrator at depth 2 (one delta light and no
    sky: deterministic at one sample)."""
    sc = SCENES[name]()
    sc.background = [0.0, 0.0, 0.0]
    req = sc.request(8)
    ref = direct(req, 8)
    traced, _ = path(req, 8, 1, 0, 2)
    lit = ref.hit
    assert abs(traced[lit] - ref.rgb[lit]).max() <= 1e-5 * max(1.0, ref.rgb.max())
