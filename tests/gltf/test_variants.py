"""KHR_materials_variants: `scene.gltf.variant` picks each primitive's material from its
mappings; no variant keeps the primitives' own; unknown names and files without variants
are refused naming the file's variants."""

from __future__ import annotations

import pytest

from renderer.gltf import GltfError, import_gltf, inspect_gltf
from tests.gltf import raycast as rc
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import MemoryScenes, render, request
from tests.readers import gltf_validator, levels_from_output

RED, GREEN, BLUE, WHITE = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0)
NAMES = ["midnight", "beach", "street"]


def lamp() -> tuple[GltfBuilder, dict[str, int]]:
    """Two emissive quads: the shade at -Z (green; red in 'midnight', blue in 'beach' and
    'street') and the base at +Z (white; red in 'street' only)."""
    b = GltfBuilder()
    mats = {
        name: b.add_material(base_color=(0, 0, 0, 1), emissive=colour)
        for name, colour in (("red", RED), ("green", GREEN), ("blue", BLUE), ("white", WHITE))
    }
    b.add_variants(NAMES)
    pos, uv, idx = quad_arrays(2.0, 2.0)
    shade = b.primitive(pos, idx, uv0=uv, material=mats["green"])
    b.map_variants(shade, [(mats["red"], [0]), (mats["blue"], [1, 2])])
    base = b.primitive(pos, idx, uv0=uv, material=mats["white"])
    b.map_variants(base, [(mats["red"], [2])])
    b.add_node(mesh=b.add_mesh([shade]), translation=(0.0, 0.0, -2.0), root=True)
    turn = (0.0, 1.0, 0.0, 0.0)  # faces the origin from +Z
    b.add_node(mesh=b.add_mesh([base]), translation=(0.0, 0.0, 2.0), rotation=turn, root=True)
    return b, mats


def _materials(data: bytes, variant: str | None) -> list[int]:
    return [item.material for item in import_gltf(data, variant=variant).items]


def test_the_test_file_passes_the_khronos_validator() -> None:
    report = gltf_validator(lamp()[0].glb())
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]


def test_each_variant_maps_its_primitives_and_none_keeps_their_own() -> None:
    b, m = lamp()
    data = b.glb()
    assert _materials(data, None) == [m["green"], m["white"]]
    assert _materials(data, "midnight") == [m["red"], m["white"]]
    assert _materials(data, "beach") == [m["blue"], m["white"]]
    assert _materials(data, "street") == [m["blue"], m["red"]]
    info = inspect_gltf(data)
    assert info.variants == NAMES
    assert not any("KHR_materials_variants" in w for w in info.warnings)


def test_unknown_variant_and_file_without_variants_are_refused() -> None:
    data = lamp()[0].glb()
    with pytest.raises(GltfError) as err:
        import_gltf(data, variant="noon")
    assert err.value.path == "extensions.KHR_materials_variants"
    assert all(repr(n) in err.value.message for n in NAMES)
    plain = GltfBuilder()
    pos, uv, idx = quad_arrays()
    plain.add_node(mesh=plain.add_mesh([plain.primitive(pos, idx)]), root=True)
    with pytest.raises(GltfError, match="no material variants"):
        import_gltf(plain.glb(), variant="midnight")
    assert inspect_gltf(plain.glb()).variants == []


@pytest.mark.parametrize(
    ("where", "value"), [("material", 99), ("variants", [5]), ("variants", "0")]
)
def test_broken_mappings_are_refused_at_upload(where: str, value: object) -> None:
    b, _ = lamp()
    b.doc["meshes"][0]["primitives"][0]["extensions"]["KHR_materials_variants"]["mappings"][1][
        where
    ] = value
    with pytest.raises(GltfError) as err:
        inspect_gltf(b.glb())
    path = "meshes[0].primitives[0].extensions.KHR_materials_variants.mappings[1]"
    assert err.value.path.startswith(f"{path}.{where}")


def test_a_variant_renders_its_materials() -> None:
    scenes = MemoryScenes()
    scene_id = scenes.add(lamp()[0].glb())
    eye = (0.0, 0.0, 0.0)
    front, back = rc.project(eye, (0.0, 0.0, -2.0), 16), rc.project(eye, (0.0, 0.0, 2.0), 16)
    seen = {}
    for variant in (None, "midnight", "street"):
        body = request(None, 16, scene={"gltf": {"id": scene_id, "variant": variant}})
        (level,) = levels_from_output("png", "faces", render(body, scenes).data)
        seen[variant] = (tuple(level[front][:3]), tuple(level[back][:3]))
    assert seen[None] == ((0, 255, 0), (255, 255, 255))
    assert seen["midnight"] == ((255, 0, 0), (255, 255, 255))
    assert seen["street"] == ((0, 0, 255), (255, 0, 0))
