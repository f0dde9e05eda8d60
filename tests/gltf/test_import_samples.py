"""Every real sample in ../shared/gltf imports with the outcome its name tests."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from renderer.gltf import GltfError, import_gltf, inspect_gltf
from renderer.gltf.model import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT
from renderer.scenefile import load_scene_file
from tests.gltf.samples import sample


def load(name: str):
    data, folder = sample(name)
    return import_gltf(data, resolve=lambda uri: (folder / uri).read_bytes())


# (asset, triangles in its scene): the counts in the samples' README.
TRIANGLES = [
    ("AlphaBlendModeTest", 61),
    ("BoxMeshopt", 12),
    ("BoxVertexColors", 12),
    ("DamagedHelmet", 15452),
    ("Duck-Draco", 4212),
    ("Fox", 576),
    ("LightsPunctualLamp", 6000),
    ("MultiUVTest", 12),
    ("NormalTangentTest", 7774),
    ("OrientationTest", 524),
    ("TextureCoordinateTest", 10),
    ("TextureSettingsTest", 72),
    ("TextureTransformTest", 24),
]


@pytest.mark.parametrize(("name", "triangles"), TRIANGLES)
def test_sample_imports_with_its_triangles(name: str, triangles: int) -> None:
    scene = load(name)
    assert scene.triangle_count == triangles
    for item in scene.items:
        assert item.indices.dtype == np.uint32 and int(item.indices.max()) < len(item.positions)
        assert np.allclose(np.linalg.norm(item.normals, axis=1), 1.0, atol=1e-4)
        assert 0 <= item.material < len(scene.materials)
    assert np.all(np.array(scene.bounds_min) <= np.array(scene.bounds_max))


def test_glb_samples_inspect_like_they_import() -> None:
    data, _ = sample("DamagedHelmet")
    info = inspect_gltf(data)
    assert (info.triangles, info.nodes, info.meshes, info.materials, info.textures) == (
        15452,
        1,
        1,
        1,
        5,
    )
    assert info.scenes == 1 and info.scene_triangles == [15452]
    scene = import_gltf(data)
    assert info.bounds_min == scene.bounds_min and info.bounds_max == scene.bounds_max


def test_duck_draco_decodes() -> None:
    scene = load("Duck-Draco")
    (item,) = scene.items
    assert item.triangle_count == 4212 and len(item.positions) == 2399
    assert item.uv0 is not None and scene.images[0].shape[2] == 4
    # The accessors' min/max (written by the encoder) bound the decoded positions, placed by
    # the node's transform: the duck is about 1.6 m tall.
    assert 1.5 < scene.bounds_max[1] - scene.bounds_min[1] < 1.6


def test_gltf_with_external_files_needs_a_resolver() -> None:
    data, _ = sample("Duck-Draco")
    with pytest.raises(GltfError) as err:
        import_gltf(data)
    assert err.value.path == "buffers[0].uri"
    assert "external URIs are not allowed" in err.value.message


def test_box_meshopt_decodes_to_the_unit_cube() -> None:
    # Its fallback buffer holds no data, so this is the meshoptimizer decoder's output.
    scene = load("BoxMeshopt")
    (item,) = scene.items
    assert scene.bounds_min == pytest.approx((-0.5, -0.5, -0.5), abs=1e-6)
    assert scene.bounds_max == pytest.approx((0.5, 0.5, 0.5), abs=1e-6)
    # Every face is an axis-aligned unit normal, on the side of the cube it points to.
    assert np.allclose(np.abs(item.normals).max(axis=1), 1.0)
    centre = item.positions[item.indices.reshape(-1, 3)].mean(axis=1)
    normal = item.normals[item.indices.reshape(-1, 3)[:, 0]]
    assert np.allclose(np.sum(centre * normal, axis=1), 0.5, atol=1e-5)
    assert scene.materials[item.material].base_color[:3] == pytest.approx((0.8, 0, 0))


def test_stained_glass_lamp_ktx2_textures_are_decoded() -> None:
    """KTX2 only (ETC1S and UASTC + zstd, KHR_texture_basisu required): every image decodes
    at the size its own KTX2 header gives (read here), with content, not a constant."""
    scene = load("StainedGlassLamp-KTX-BasisU")
    assert scene.triangle_count == 35_132
    data, folder = sample("StainedGlassLamp-KTX-BasisU")
    doc = json.loads(data)
    sizes = {
        struct.unpack_from("<II", (folder / im["uri"]).read_bytes(), 20) for im in doc["images"]
    }
    assert len(scene.images) >= 15
    for img in scene.images:
        assert (img.shape[1], img.shape[0]) in sizes and img.dtype == np.uint8
        assert img[..., :3].std() > 1.0
    assert not [w for w in scene.warnings if "basisu" in w.lower()]
    for ext in ("transmission", "volume"):  # drawn, approximated: the warning says how
        assert any(f"KHR_materials_{ext}: approximated" in w for w in scene.warnings), ext
    assert not [w for w in scene.warnings if "ignored" in w]
    assert any(m.layers.transmission > 0 and m.layers.thickness > 0 for m in scene.materials)
    for ext in ("clearcoat", "ior"):  # drawn (tests/gltf/test_render_layers.py)
        assert not [w for w in scene.warnings if f"KHR_materials_{ext}" in w], ext
    coated = [m for m in scene.materials if m.layers.clearcoat > 0]
    assert coated and any(m.layers.ior != 1.5 for m in scene.materials)
    # KHR_materials_variants is read (scene.gltf.variant): no warning, its names listed.
    assert not [w for w in scene.warnings if "KHR_materials_variants" in w]
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    packed = load_scene_file(folder / "StainedGlassLamp.gltf").data  # packed as the CLI packs it
    assert inspect_gltf(packed).variants == names and len(names) > 1


def test_fox_warns_about_its_skin() -> None:
    scene = load("Fox")
    assert any("skin" in w for w in scene.warnings)


def test_lights_punctual_lamp_has_five_point_lights() -> None:
    scene = load("LightsPunctualLamp")
    assert [light.type for light in scene.lights] == ["point"] * 5
    assert all(light.intensity > 0 for light in scene.lights)
    assert any("KHR_materials_transmission: approximated" in w for w in scene.warnings)
    assert not [w for w in scene.warnings if "ignored" in w]
    # Each light sits at its node's translation (the matrices' last column in the file) and
    # shines along its node's -Z, which these matrices (a -90 degree turn about X) send to -Y.
    assert scene.lights[1].position == pytest.approx((0.17545623, -0.76421988, -0.00570408))
    assert scene.lights[2].position == pytest.approx((0.13761821, 2.06698370, -1.17898643))
    for light in scene.lights:
        assert light.direction == pytest.approx((0.0, -1.0, 0.0), abs=1e-6)
    assert scene.lights[4].intensity == 180.0
    assert scene.lights[0].color == pytest.approx((1.0, 0.631875, 0.2390998), abs=1e-6)


def test_texture_coordinate_test_has_a_primitive_without_texcoord_0() -> None:
    scene = load("TextureCoordinateTest")
    assert sum(item.uv0 is None for item in scene.items) == 1
    assert sum(item.uv0 is not None for item in scene.items) == 4


def test_alpha_blend_mode_test_modes_and_cutoffs() -> None:
    scene = load("AlphaBlendModeTest")
    modes = {(m.alpha_mode, m.alpha_cutoff) for m in scene.materials if m.alpha_mode == "MASK"}
    assert {c for _, c in modes} >= {0.25, 0.5, 0.75}
    assert any(m.alpha_mode == "BLEND" for m in scene.materials)


def test_texture_settings_test_samplers_and_double_sided() -> None:
    scene = load("TextureSettingsTest")
    wraps = {
        (t.sampler.wrap_s, t.sampler.wrap_t)
        for m in scene.materials
        if (t := m.base_color_texture) is not None
    }
    assert {(REPEAT, REPEAT), (CLAMP_TO_EDGE, REPEAT), (MIRRORED_REPEAT, REPEAT)} <= wraps
    assert {m.double_sided for m in scene.materials} == {True, False}


def test_texture_transform_test_rotation_matrix() -> None:
    scene = load("TextureTransformTest")
    c, s = math.cos(0.392699), math.sin(0.392699)
    rotation = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    found = [m.base_color_texture.transform for m in scene.materials if m.base_color_texture]
    assert any(np.allclose(t, rotation, atol=1e-6) for t in found)
    assert any(np.allclose(t, [[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]]) for t in found)


def test_multi_uv_test_uses_the_second_uv_set() -> None:
    scene = load("MultiUVTest")
    (item,) = scene.items
    assert item.uv0 is not None and item.uv1 is not None
    m = scene.materials[item.material]
    assert {m.base_color_texture.texcoord, m.emissive_texture.texcoord} == {0, 1}


def test_normal_tangent_test_derives_tangents() -> None:
    scene = load("NormalTangentTest")
    (item,) = scene.items
    assert scene.materials[item.material].normal_texture is not None
    t = item.tangents
    assert t is not None and t.shape == (len(item.positions), 4)
    assert np.allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-5)
    assert np.abs(np.sum(t[:, :3] * item.normals, axis=1)).max() < 1e-5
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


def test_orientation_test_places_its_nodes() -> None:
    scene = load("OrientationTest")
    assert len(scene.items) == 13
    centres = np.array([it.positions.mean(axis=0) for it in scene.items])
    # Its arrows sit around the centre on every axis: the nodes' transforms were applied.
    assert (centres.max(axis=0) - centres.min(axis=0) > 1.0).sum() >= 2
