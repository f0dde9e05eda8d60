"""Conversions checked against values computed by hand (the builder writes the files)."""

from __future__ import annotations

import io
import json
import math
import struct

import numpy as np
import pytest
from PIL import Image

from renderer.gltf import import_gltf, inspect_gltf
from tests.gltf.builder import (
    LINES,
    MIRROR,
    NEAREST,
    POINTS,
    TRIANGLE_FAN,
    TRIANGLE_STRIP,
    GltfBuilder,
    glb_from_json,
    quad_arrays,
)

UP = np.array([[0, 0, 1]] * 5, np.float32)
FIVE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0]], np.float32)


def one_mesh(prim_kwargs: dict, node_kwargs: dict | None = None, b: GltfBuilder | None = None):
    b = b or GltfBuilder()
    mesh = b.add_mesh([b.primitive(**prim_kwargs)])
    b.add_node(mesh=mesh, **(node_kwargs or {}))
    return b


def test_strip_and_fan_follow_the_spec_vertex_order() -> None:
    strip = import_gltf(one_mesh({"positions": FIVE, "normals": UP, "mode": TRIANGLE_STRIP}).glb())
    # p_i = (v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)})
    assert strip.items[0].indices.tolist() == [0, 1, 2, 1, 3, 2, 2, 3, 4]
    fan = import_gltf(one_mesh({"positions": FIVE, "normals": UP, "mode": TRIANGLE_FAN}).glb())
    # p_i = (v_{i+1}, v_{i+2}, v_0)
    assert fan.items[0].indices.tolist() == [1, 2, 0, 2, 3, 0, 3, 4, 0]
    indexed = import_gltf(
        one_mesh(
            {
                "positions": FIVE,
                "normals": UP,
                "indices": np.array([4, 3, 2, 1]),
                "mode": TRIANGLE_STRIP,
                "index_dtype": np.uint8,
            }
        ).glb()
    )
    assert indexed.items[0].indices.tolist() == [4, 3, 2, 3, 1, 2]


def test_points_and_lines_are_skipped_with_a_warning() -> None:
    b = GltfBuilder()
    pos, _, idx = quad_arrays()
    mesh = b.add_mesh(
        [b.primitive(pos, mode=POINTS), b.primitive(pos, mode=LINES), b.primitive(pos, idx)]
    )
    b.add_node(mesh=mesh)
    scene = import_gltf(b.glb())
    assert scene.triangle_count == 2 and len(scene.items) == 1
    assert any("points and lines" in w for w in scene.warnings)


def test_trs_is_translate_rotate_scale_and_parents_apply_last() -> None:
    tri = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    b = GltfBuilder()
    mesh = b.add_mesh([b.primitive(tri, normals=np.tile([0, 0, 1], (3, 1)))])
    s = math.sqrt(0.5)
    child = b.add_node(mesh=mesh, translation=(1, 2, 3), rotation=(0, 0, s, s), scale=(2, 2, 2))
    b.add_node(children=[child], translation=(10, 0, 0))
    scene = import_gltf(b.glb())
    # (1,0,0): scale -> (2,0,0), rotate 90 deg about Z -> (0,2,0), + (1,2,3), + parent (10,0,0)
    assert scene.items[0].positions[0] == pytest.approx((11, 4, 3), abs=1e-6)
    # (0,1,0) -> (0,2,0) -> (-2,0,0) -> (-1,2,3) -> (9,2,3)
    assert scene.items[0].positions[1] == pytest.approx((9, 2, 3), abs=1e-6)
    assert scene.items[0].positions[2] == pytest.approx((11, 2, 5), abs=1e-6)


def test_trs_scales_along_the_node_axes_before_rotating() -> None:
    # A non-uniform scale shows the order: S before R stretches the mesh's own X (which then
    # turns to Y); R before S would stretch the parent's X. The parent's own non-uniform
    # scale applies after the child's whole matrix.
    tri = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    b = GltfBuilder()
    mesh = b.add_mesh([b.primitive(tri, normals=np.tile([0, 0, 1], (3, 1)))])
    s = math.sqrt(0.5)
    child = b.add_node(mesh=mesh, rotation=(0, 0, s, s), scale=(3, 1, 1))
    b.add_node(children=[child], scale=(1, 2, 1))
    positions = import_gltf(b.glb()).items[0].positions
    # (1,0,0) -> (3,0,0) -> (0,3,0) -> (0,6,0); (0,1,0) -> (-1,0,0); (0,0,1) stays
    assert np.allclose(positions, [[0, 6, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-6)


def test_matrix_node_equals_its_trs_and_is_read_column_major() -> None:
    tri = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    m = np.array([[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]], float)
    b = GltfBuilder()
    mesh = b.add_mesh([b.primitive(tri, normals=np.tile([0, 0, 1], (3, 1)))])
    b.add_node(mesh=mesh, matrix=m)
    doc_matrix = b.doc["nodes"][0]["matrix"]
    assert doc_matrix[12:15] == [1, 2, 3]  # translation is the last column, stored last
    scene = import_gltf(b.glb())
    assert scene.items[0].positions[0] == pytest.approx((1, 4, 3), abs=1e-6)


def test_mirrored_node_reverses_winding_and_keeps_normals_outward() -> None:
    pos, uv, idx = quad_arrays()
    b = one_mesh({"positions": pos, "indices": idx}, {"scale": (-1, 1, 1)})
    item = import_gltf(b.glb()).items[0]
    tri = item.positions[item.indices.reshape(-1, 3)]
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(face[:, 2] > 0)  # still counter-clockwise seen from +Z
    assert np.allclose(item.normals, [0, 0, 1])
    with_normals = one_mesh(
        {"positions": pos, "indices": idx, "normals": np.tile([0, 0, 1], (4, 1))},
        {"scale": (-1, 1, 1)},
    )
    item = import_gltf(with_normals.glb()).items[0]
    assert item.indices.tolist() == [0, 2, 1, 0, 3, 2]
    assert np.allclose(item.normals, [0, 0, 1])


def test_flat_normals_when_normal_is_missing() -> None:
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 0, -1]], np.float32)  # CCW seen from +Y
    item = import_gltf(one_mesh({"positions": tri}).glb()).items[0]
    assert np.allclose(item.normals, [0, 1, 0])


def test_normal_matrix_for_non_uniform_scale() -> None:
    # A 45-degree slope scaled 2x along X: the normal follows the inverse transpose.
    tri = np.array([[0, 0, 0], [1, 1, 0], [0, 0, -1]], np.float32)
    n = np.tile([-1, 1, 0], (3, 1)) / math.sqrt(2)
    item = import_gltf(
        one_mesh({"positions": tri, "normals": n}, {"scale": (2, 1, 1)}).glb()
    ).items[0]
    assert item.normals[0] == pytest.approx(np.array([-0.5, 1, 0]) / math.sqrt(1.25), abs=1e-6)


def test_instancing_bakes_one_item_per_node() -> None:
    pos, _, idx = quad_arrays()
    b = GltfBuilder()
    mesh = b.add_mesh([b.primitive(pos, idx)])
    b.add_node(mesh=mesh, translation=(-5, 0, 0))
    b.add_node(mesh=mesh, translation=(5, 0, 0))
    scene = import_gltf(b.glb())
    assert [it.positions[:, 0].mean() for it in scene.items] == pytest.approx([-5, 5])
    assert scene.bounds_min == pytest.approx((-5.5, -0.5, 0)) and scene.bounds_max[0] == 5.5


def test_sparse_accessor_substitutes_values() -> None:
    b = GltfBuilder()
    base = b.add_accessor(np.zeros((4, 3), np.float32))
    b.doc["accessors"][base]["sparse"] = {
        "count": 2,
        "indices": {
            "bufferView": b.add_buffer_view(np.array([1, 3], np.uint16).tobytes()),
            "componentType": 5123,
        },
        "values": {
            "bufferView": b.add_buffer_view(np.array([[1, 0, 0], [0, 1, 0]], np.float32).tobytes())
        },
    }
    # A sparse accessor without a bufferView starts from zeros.
    empty = {
        "componentType": 5126,
        "count": 4,
        "type": "VEC3",
        "sparse": dict(b.doc["accessors"][base]["sparse"]),
    }
    b.doc["accessors"].append(empty)
    mesh = b.add_mesh(
        [
            {"attributes": {"POSITION": base}},
            {"attributes": {"POSITION": len(b.doc["accessors"]) - 1}},
        ]
    )
    b.doc["meshes"][mesh]["primitives"][0]["indices"] = b.add_accessor(
        np.array([0, 1, 3], np.uint32)
    )
    b.doc["meshes"][mesh]["primitives"][1]["indices"] = b.add_accessor(
        np.array([0, 1, 3], np.uint32)
    )
    b.add_node(mesh=mesh)
    scene = import_gltf(b.glb())
    for item in scene.items:
        assert item.positions.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]  # unwelded


def test_normalized_integers_and_quantized_positions() -> None:
    b = GltfBuilder()
    b.use_extension("KHR_mesh_quantization", required=True)
    pos = b.add_accessor(np.array([[0, 0, 0], [100, 0, 0], [0, 100, 0]], np.int16))
    uv = b.add_accessor(np.array([[0, 0], [255, 0], [0, 255]], np.uint8), normalized=True)
    nrm = b.add_accessor(np.array([[0, 0, 127]] * 3, np.int8), normalized=True)
    col = b.add_accessor(
        np.array([[65535, 0, 32768, 65535], [0, 0, 0, 0], [1, 2, 3, 4]], np.uint16), normalized=True
    )
    tex1 = b.add_accessor(np.array([[-128, 127], [-127, 0], [0, 64]], np.int8), normalized=True)
    mesh = b.add_mesh(
        [
            {
                "attributes": {
                    "POSITION": pos,
                    "TEXCOORD_0": uv,
                    "NORMAL": nrm,
                    "COLOR_0": col,
                    "TEXCOORD_1": tex1,
                }
            }
        ]
    )
    b.add_node(mesh=mesh, scale=(0.01, 0.01, 0.01))
    item = import_gltf(b.glb()).items[0]
    assert item.positions[1] == pytest.approx((1, 0, 0))
    assert item.uv0[1] == pytest.approx((1, 0))
    assert np.allclose(item.normals, [0, 0, 1])
    assert item.colors[0] == pytest.approx((1, 0, 32768 / 65535, 1))
    # signed: max(c / 127, -1)
    assert np.allclose(item.uv1, [[-1, 1], [-1, 0], [0, 64 / 127]])


def test_color_0_vec3_gets_alpha_one() -> None:
    pos, _, idx = quad_arrays()
    c = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.uint8) * 255
    item = import_gltf(
        one_mesh(
            {
                "positions": pos,
                "indices": idx,
                "colors": c,
                "colors_normalized": True,
                "normals": np.tile([0, 0, 1], (4, 1)),
            }
        ).glb()
    ).items[0]
    assert item.colors.tolist() == [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1], [1, 1, 1, 1]]


def spec_uv_transform(ox, oy, sx, sy, rotation) -> np.ndarray:
    """KHR_texture_transform's `translation * rotation * scale`, the three matrices written
    as the extension's spec lays them out (rotation rows (cos, sin), (-sin, cos))."""
    c, s = math.cos(rotation), math.sin(rotation)
    translation = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]])
    turn = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    return translation @ turn @ np.diag([sx, sy, 1])


def test_spec_uv_transform_reads_the_spec_example() -> None:
    """The spec's own example: offset (0, 1), rotation pi/2, scale 0.5 "utilizes only the
    lower left quadrant of the source image, rotated clockwise 90 degrees" (v points down):
    the quad's top-left corner shows the image's bottom-left, its top-right the middle of
    the image's left edge. This pins the rotation's sign of the reference below."""
    m = spec_uv_transform(0, 1, 0.5, 0.5, math.pi / 2)
    assert m @ [0, 0, 1] == pytest.approx([0, 1, 1])
    assert m @ [1, 0, 1] == pytest.approx([0, 0.5, 1])
    assert m @ [1, 1, 1] == pytest.approx([0.5, 0.5, 1])


def test_texture_transform_matrix_is_the_spec_and_texcoord_overrides() -> None:
    """A rotation with a non-uniform scale: the order of the three matters (three.js's
    Matrix3.setUvTransform scales after the rotation, and differs here)."""
    b = GltfBuilder()
    tex = b.add_texture(b.add_image(np.zeros((2, 2, 4), np.uint8)))
    t = {"offset": [0.25, -0.5], "rotation": 0.7, "scale": [2.0, 3.0], "texCoord": 1}
    t2 = {"offset": [-0.1, 0.4], "rotation": -1.2, "scale": [0.5, 4.0]}
    mat = b.add_material(
        base_color_texture=b.tex(tex, texcoord=0, transform=t),
        emissive_texture=b.tex(tex, texcoord=1, transform=t2),
        metallic_roughness_texture=b.tex(tex),
    )
    pos, uv, idx = quad_arrays()
    one_mesh({"positions": pos, "indices": idx, "uv0": uv, "uv1": uv, "material": mat}, b=b)
    m = import_gltf(b.glb()).materials[mat]
    ref = m.base_color_texture
    assert np.allclose(ref.transform, spec_uv_transform(0.25, -0.5, 2.0, 3.0, 0.7), atol=1e-6)
    assert ref.texcoord == 1
    em = m.emissive_texture
    assert np.allclose(em.transform, spec_uv_transform(-0.1, 0.4, 0.5, 4.0, -1.2), atol=1e-6)
    assert em.texcoord == 1
    assert np.allclose(m.metallic_roughness_texture.transform, np.eye(3))
    # The rotation turns the image counter-clockwise as seen (v points down in glTF UVs):
    # u' = M (u, v, 1) with a quarter turn sends (1, 0) to (0, -1).
    q = spec_uv_transform(0, 0, 1, 1, math.pi / 2)
    assert q @ [1, 0, 1] == pytest.approx([0, -1, 1])


def test_materials_factors_samplers_and_default() -> None:
    b = GltfBuilder()
    img = b.add_image(np.full((3, 5, 4), 200, np.uint8))
    tex = b.add_texture(img, b.add_sampler(mag=NEAREST, min=NEAREST, wrap_s=MIRROR))
    mat = b.add_material(
        base_color=(0.5, 0.25, 1.0, 0.5),
        metallic=0.2,
        roughness=0.7,
        emissive=(1.0, 0.5, 0.0),
        emissive_strength=4.0,
        emissive_texture=b.tex(tex),
        normal_texture=b.tex(tex, scale=0.5),
        occlusion_texture=b.tex(tex, strength=0.3),
        alpha_mode="MASK",
        alpha_cutoff=0.3,
        double_sided=True,
        unlit=True,
    )
    pos, uv, idx = quad_arrays()
    normals = np.tile([0, 0, 1], (4, 1))
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, normals=normals, material=mat)]))
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx)]))
    scene = import_gltf(b.glb())
    m = scene.materials[scene.items[0].material]
    assert m.base_color == (0.5, 0.25, 1.0, 0.5) and (m.metallic, m.roughness) == (0.2, 0.7)
    assert m.emissive == (4.0, 2.0, 0.0)
    assert (m.normal_scale, m.occlusion_strength, m.alpha_mode, m.alpha_cutoff) == (
        0.5,
        0.3,
        "MASK",
        0.3,
    )
    assert m.double_sided and m.unlit
    s = m.emissive_texture.sampler
    assert (s.mag_filter, s.min_filter, s.wrap_s, s.wrap_t, s.mipmaps) == (
        NEAREST,
        NEAREST,
        MIRROR,
        10497,
        False,
    )
    assert scene.images[m.emissive_texture.image].shape == (3, 5, 4)
    # The primitive without a material gets the default one, appended last.
    default = scene.materials[scene.items[1].material]
    assert scene.items[1].material == len(scene.materials) - 1
    assert (default.base_color, default.metallic, default.roughness) == ((1, 1, 1, 1), 1, 1)
    # A normal map without TANGENT: tangents are derived (u runs along +X, v down -Y).
    t = scene.items[0].tangents
    assert np.allclose(t, [[1, 0, 0, 1]] * 4, atol=1e-6)


def test_derived_tangent_handedness_follows_mirrored_uvs() -> None:
    b = GltfBuilder()
    tex = b.add_texture(b.add_image(np.zeros((2, 2, 4), np.uint8)))
    mat = b.add_material(normal_texture=b.tex(tex))
    pos, uv, idx = quad_arrays()
    flipped = uv.copy()
    flipped[:, 1] = 1 - flipped[:, 1]  # v up: the bitangent flips
    normals = np.tile([0, 0, 1], (4, 1))
    one_mesh(
        {"positions": pos, "indices": idx, "uv0": flipped, "normals": normals, "material": mat}, b=b
    )
    t = import_gltf(b.glb()).items[0].tangents
    assert np.allclose(t, [[1, 0, 0, -1]] * 4, atol=1e-6)


def test_image_formats_decode_to_rgba() -> None:
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[:, :3] = (255, 0, 0)
    b = GltfBuilder()
    for fmt, mime in (("PNG", "image/png"), ("JPEG", "image/jpeg"), ("WEBP", "image/webp")):
        out = io.BytesIO()
        Image.fromarray(rgb).save(out, format=fmt, **({"lossless": True} if fmt == "WEBP" else {}))
        b.add_texture(b.add_image(out.getvalue(), mime))
    mats = [b.add_material(base_color_texture=b.tex(t)) for t in range(3)]
    b.doc["textures"][2] = {"extensions": {"EXT_texture_webp": {"source": 2}}}
    b.use_extension("EXT_texture_webp", required=True)
    pos, uv, idx = quad_arrays()
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=m) for m in mats]))
    scene = import_gltf(b.glb())
    assert len(scene.images) == 3
    for img in scene.images:
        assert img.shape == (4, 6, 4) and img.dtype == np.uint8
        assert np.all(img[..., 3] == 255)
        assert abs(int(img[0, 0, 0]) - 255) < 24 and int(img[0, 5, 0]) < 24  # JPEG is lossy
    assert np.array_equal(scene.images[0][..., :3], rgb)


def test_lights_are_placed_by_their_nodes() -> None:
    b = GltfBuilder()
    s = math.sqrt(0.5)
    spot_node = b.add_node(translation=(1, 2, 3), rotation=(-s, 0, 0, s))  # -Z turned to -Y
    sun_node = b.add_node(rotation=(0, s, 0, s))  # -Z turned to -X
    b.add_light(
        "spot",
        node=spot_node,
        color=(1, 0.5, 0.25),
        intensity=7.0,
        range=9.0,
        inner_cone_angle=0.1,
        outer_cone_angle=0.6,
    )
    b.add_light("directional", node=sun_node, intensity=3.0)
    b.add_node(children=[], translation=(0, 0, 0))
    scene = import_gltf(b.glb())
    spot, sun = scene.lights
    assert spot.type == "spot" and spot.position == pytest.approx((1, 2, 3))
    assert spot.direction == pytest.approx((0, -1, 0), abs=1e-9)
    assert (spot.color, spot.intensity, spot.range) == ((1, 0.5, 0.25), 7.0, 9.0)
    assert (spot.inner_cone_angle, spot.outer_cone_angle) == (0.1, 0.6)
    assert sun.type == "directional" and sun.direction == pytest.approx((-1, 0, 0), abs=1e-9)
    assert sun.range is None and sun.color == (1, 1, 1)


def test_morph_targets_use_default_weights() -> None:
    b = GltfBuilder()
    pos, _, idx = quad_arrays()
    prim = b.primitive(pos, idx, normals=np.tile([0, 0, 1], (4, 1)))
    prim["targets"] = [
        {"POSITION": b.add_accessor(np.tile([0, 0, 1], (4, 1)).astype(np.float32))},
        {"POSITION": b.add_accessor(np.tile([1, 0, 0], (4, 1)).astype(np.float32))},
    ]
    b.add_node(mesh=b.add_mesh([prim], weights=[0.5, 0.0]))
    node_weights = b.add_node(mesh=0)
    b.doc["nodes"][node_weights]["weights"] = [0.0, 2.0]
    scene = import_gltf(b.glb())
    assert np.allclose(scene.items[0].positions[:, 2], 0.5)
    assert np.allclose(scene.items[1].positions[:, 0], pos[:, 0] + 2)
    assert any("morph targets" in w for w in scene.warnings)


def test_gltf_json_with_data_uris_equals_the_glb() -> None:
    pos, uv, idx = quad_arrays()
    b = GltfBuilder()
    tex = b.add_texture(b.add_image(np.full((2, 2, 4), 9, np.uint8)))
    mat = b.add_material(base_color_texture=b.tex(tex))
    one_mesh({"positions": pos, "indices": idx, "uv0": uv, "material": mat}, b=b)
    a, c = import_gltf(b.glb()), import_gltf(b.gltf())
    assert np.array_equal(a.items[0].positions, c.items[0].positions)
    assert np.array_equal(a.images[0], c.images[0])


def test_inspect_counts_the_whole_file() -> None:
    b = GltfBuilder()
    pos, _, idx = quad_arrays()
    mesh = b.add_mesh([b.primitive(pos, idx)])
    n0 = b.add_node(mesh=mesh)
    n1 = b.add_node(mesh=mesh, translation=(0, 5, 0))
    n2 = b.add_node(mesh=mesh, translation=(0, 9, 0))
    b.add_light("point", node=n2)
    b.add_scene([n0])
    b.add_scene([n1, n2])
    b.doc["scene"] = 1
    info = inspect_gltf(b.glb())
    assert (info.triangles, info.nodes, info.meshes, info.lights) == (4, 3, 1, 1)
    assert (info.scenes, info.default_scene, info.scene_triangles) == (2, 1, [2, 4])
    assert info.bounds_min == pytest.approx((-0.5, 4.5, 0))
    assert info.extensions_used == ["KHR_lights_punctual"]
    assert import_gltf(b.glb(), scene=0).triangle_count == 2


def test_glb_ignores_unknown_chunks() -> None:
    glb = one_mesh({"positions": FIVE[:3]}).glb()
    extra = struct.pack("<II", 4, 0x12345678) + b"abcd"
    patched = glb[:8] + struct.pack("<I", len(glb) + len(extra)) + glb[12:] + extra
    assert import_gltf(patched).triangle_count == 1


def grid(n: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An n x n vertex grid in z = 0 facing +Z with UVs: positions, uv, indices."""
    ys, xs = np.mgrid[0:n, 0:n]
    pos = np.stack([xs.ravel(), ys.ravel(), np.zeros(n * n)], axis=1).astype(np.float32) / (n - 1)
    uv = pos[:, :2].copy()
    q = (ys[:-1, :-1] * n + xs[:-1, :-1]).ravel()
    idx = np.stack([q, q + 1, q + n + 1, q, q + n + 1, q + n], axis=1).ravel().astype(np.uint32)
    return pos, uv, idx


def test_meshopt_round_trip_through_the_reference_encoder() -> None:
    import meshoptimizer

    pos, uv, idx = grid()
    normals = np.tile(np.float32([0, 0, 1]), (len(pos), 1))
    vertices = np.concatenate([pos, uv, normals], axis=1)  # 32 bytes a vertex
    b = GltfBuilder()
    b.use_extension("EXT_meshopt_compression", required=True)
    encoded_v = meshoptimizer.encode_vertex_buffer(vertices, len(vertices), 32)
    encoded_i = meshoptimizer.encode_index_buffer(idx, len(idx), len(pos))
    v_src = b.add_buffer_view(encoded_v)
    i_src = b.add_buffer_view(encoded_i)
    srcs = b.doc["bufferViews"]
    b.doc["bufferViews"] = []
    # Views into the fallback buffer (1), which holds no data: only the decoder can serve them.
    for src, length, stride, mode, count in (
        (srcs[v_src], vertices.nbytes, 32, "ATTRIBUTES", len(vertices)),
        (srcs[i_src], idx.nbytes, 4, "TRIANGLES", len(idx)),
    ):
        b.doc["bufferViews"].append(
            {
                "buffer": 1,
                "byteOffset": 0,
                "byteLength": length,
                **({"byteStride": stride} if mode == "ATTRIBUTES" else {}),
                "extensions": {
                    "EXT_meshopt_compression": {
                        "buffer": 0,
                        "byteOffset": src["byteOffset"],
                        "byteLength": src["byteLength"],
                        "byteStride": stride,
                        "mode": mode,
                        "count": count,
                    }
                },
            }
        )
    b.doc["accessors"] = [
        {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3"},
        {
            "bufferView": 0,
            "byteOffset": 12,
            "componentType": 5126,
            "count": len(pos),
            "type": "VEC2",
        },
        {"bufferView": 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        {
            "bufferView": 0,
            "byteOffset": 20,
            "componentType": 5126,
            "count": len(pos),
            "type": "VEC3",
        },
    ]
    attrs = {"POSITION": 0, "TEXCOORD_0": 1, "NORMAL": 3}
    b.add_node(mesh=b.add_mesh([{"attributes": attrs, "indices": 2}]))
    doc = b._finish()
    doc["buffers"] = [
        {"byteLength": len(b.bin)},
        {
            "byteLength": vertices.nbytes,
            "extensions": {"EXT_meshopt_compression": {"fallback": True}},
        },
    ]
    item = import_gltf(glb_from_json(doc, bytes(b.bin))).items[0]
    assert np.array_equal(item.positions, pos) and np.array_equal(item.uv0, uv)
    assert np.array_equal(item.normals, normals)
    # The index codec may rotate a triangle's corners (keeping its winding), nothing else.
    got, want = item.indices.reshape(-1, 3), idx.reshape(-1, 3)
    rotations = [want, want[:, [1, 2, 0]], want[:, [2, 0, 1]]]
    assert np.all(np.any([np.all(got == r, axis=1) for r in rotations], axis=0))


def test_draco_round_trip_maps_attributes_by_unique_id() -> None:
    import DracoPy

    pos, uv, idx = grid()
    normals = np.tile(np.float32([0, 0, 1]), (len(pos), 1))
    encoded = DracoPy.encode(
        pos,
        idx.reshape(-1, 3),
        normals=normals.astype(np.float64),
        tex_coord=uv.astype(np.float64),  # DracoPy wants float64
        quantization_bits=16,
        preserve_order=True,
    )
    ids = {a["attribute_type"]: a["unique_id"] for a in DracoPy.decode(encoded).attributes}
    b = GltfBuilder()
    b.use_extension("KHR_draco_mesh_compression", required=True)
    view = b.add_buffer_view(encoded)
    b.doc["accessors"] = [
        {"componentType": 5126, "count": len(pos), "type": "VEC3"},
        {"componentType": 5126, "count": len(pos), "type": "VEC3"},
        {"componentType": 5126, "count": len(pos), "type": "VEC2"},
        {"componentType": 5125, "count": len(idx), "type": "SCALAR"},
    ]
    prim = {
        "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
        "indices": 3,
        "extensions": {
            "KHR_draco_mesh_compression": {
                "bufferView": view,
                "attributes": {"POSITION": ids[0], "NORMAL": ids[1], "TEXCOORD_0": ids[3]},
            }
        },
    }
    b.add_node(mesh=b.add_mesh([prim]))
    item = import_gltf(b.glb()).items[0]
    assert item.triangle_count == len(idx) // 3
    tri_pos = item.positions[item.indices].reshape(-1, 3, 3)
    tri_uv = item.uv0[item.indices].reshape(-1, 3, 2)
    # Quantised to 16 bits: positions within 1e-4 of the grid, and each vertex's UV is still
    # its own (x, y), so the attributes were matched by id, not by order.
    assert np.allclose(tri_uv, tri_pos[..., :2], atol=1e-3)
    assert np.allclose(
        np.sort(tri_pos.reshape(-1, 3), axis=0), np.sort(pos[idx], axis=0), atol=1e-3
    )
    assert np.allclose(item.normals, [0, 0, 1], atol=1e-3)


def test_sixteen_bit_grey_png_keeps_its_high_byte() -> None:
    grey = (np.arange(16, dtype=np.uint16).reshape(4, 4) * 4000).astype(np.uint16)
    out = io.BytesIO()
    Image.fromarray(grey).save(out, format="PNG")
    b = GltfBuilder()
    tex = b.add_texture(b.add_image(out.getvalue()))
    mat = b.add_material(base_color_texture=b.tex(tex))
    pos, uv, idx = quad_arrays()
    one_mesh({"positions": pos, "indices": idx, "uv0": uv, "material": mat}, b=b)
    img = import_gltf(b.glb()).images[0]
    assert np.array_equal(img[..., 0], (grey >> 8).astype(np.uint8))
    assert np.array_equal(img[..., 2], img[..., 0]) and np.all(img[..., 3] == 255)


def test_images_and_buffers_as_data_uris() -> None:
    import base64

    b = GltfBuilder()
    png = b.add_image(np.full((2, 3, 4), 77, np.uint8))
    view = b.doc["images"][png].pop("bufferView")
    b.doc["images"][png]["uri"] = (
        "data:image/png;base64,"
        + base64.b64encode(bytes(b.bin[b.doc["bufferViews"][view]["byteOffset"] :])).decode()
    )
    mat = b.add_material(base_color_texture=b.tex(b.add_texture(png)))
    pos, uv, idx = quad_arrays()
    one_mesh({"positions": pos, "indices": idx, "uv0": uv, "material": mat}, b=b)
    doc = json.loads(b.gltf())
    # A percent-encoded (not base64) data: URI is a data: URI too.
    raw = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    doc["buffers"][0]["uri"] = "data:application/octet-stream," + "".join(f"%{c:02X}" for c in raw)
    scene = import_gltf(json.dumps(doc).encode())
    assert scene.images[0].shape == (2, 3, 4) and np.all(scene.images[0] == 77)


def test_normals_stay_unit_under_extreme_scales() -> None:
    pos, _, idx = quad_arrays()
    n = np.tile([0, 0, 1], (4, 1))
    for scale in ((1e-12, 1e-12, 1e-5), (1e12, 1e12, 1e-12), (1, 1, 1e-29)):
        b = one_mesh({"positions": pos, "indices": idx, "normals": n}, {"scale": scale})
        for item in import_gltf(b.glb()).items:
            assert np.allclose(item.normals, [0, 0, 1]), scale


def test_warnings_are_capped() -> None:
    b = GltfBuilder()
    pos, _, idx = quad_arrays()
    prims = [b.primitive(pos, mode=LINES) for _ in range(80)] + [b.primitive(pos, idx)]
    b.add_node(mesh=b.add_mesh(prims))
    for warnings in (import_gltf(b.glb()).warnings, inspect_gltf(b.glb()).warnings):
        assert len(warnings) == 51 and warnings[-1] == "... and 30 more warnings"


def instanced_quad() -> GltfBuilder:
    """A unit quad drawn three times by one node at (10, 0, 0) with EXT_mesh_gpu_instancing:
    as is, moved by (0, 5, 0), and turned 90 degrees about Z and scaled by 2."""
    b = GltfBuilder()
    pos, _, idx = quad_arrays()
    mesh = b.add_mesh([b.primitive(pos, idx, normals=np.tile([0, 0, 1], (4, 1)))])
    node = b.add_node(mesh=mesh, translation=(10, 0, 0))
    s = 32767 * math.sqrt(0.5)
    b.add_instancing(
        node,
        translation=np.array([[0, 0, 0], [0, 5, 0], [0, 0, 0]]),
        rotation=np.array([[0, 0, 0, 32767], [0, 0, 0, 32767], [0, 0, s, s]], np.int16),
        scale=np.array([[1, 1, 1], [1, 1, 1], [2, 2, 2]]),
    )
    return b


def test_gpu_instancing_draws_each_instance_under_its_node() -> None:
    scene = import_gltf(instanced_quad().glb())
    assert scene.triangle_count == 6 and len(scene.items) == 3
    first, moved, turned = (item.positions for item in scene.items)
    assert first[1] == pytest.approx((10.5, -0.5, 0))
    assert moved[1] == pytest.approx((10.5, 4.5, 0))
    # (0.5, -0.5, 0) scaled by 2 -> (1, -1, 0), turned about Z -> (1, 1, 0), + (10, 0, 0)
    assert turned[1] == pytest.approx((11, 1, 0), abs=1e-4)
    info = inspect_gltf(instanced_quad().glb())
    assert info.triangles == 6 and not any("instancing" in w for w in info.warnings)
