"""A bad file for every rule: each is refused with a GltfError naming the JSON path."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from renderer.gltf import GltfError, import_gltf, inspect_gltf
from renderer.limits import RenderLimits
from tests.gltf.builder import (
    GltfBuilder,
    costly_files,
    draco_grid_glb,
    glb_from_json,
    quad_arrays,
)


def quad(texture: bool = False) -> GltfBuilder:
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    mat = None
    if texture:
        tex = b.add_texture(b.add_image(np.zeros((4, 4, 4), np.uint8)), b.add_sampler())
        mat = b.add_material(base_color_texture=b.tex(tex))
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)]))
    return b


def refused(data: bytes | GltfBuilder, **kw) -> GltfError:
    raw = data.glb() if isinstance(data, GltfBuilder) else data
    with pytest.raises(GltfError) as err:
        import_gltf(raw, **kw)
    return err.value


def test_a_valid_quad_imports() -> None:
    assert import_gltf(quad(texture=True).glb()).triangle_count == 2


# -- container -----------------------------------------------------------------------
def test_glb_header_rules() -> None:
    glb = quad().glb()
    assert refused(b"glTF" + glb[4:10]).path == "glb"
    assert refused(glb[:4] + struct.pack("<I", 1) + glb[8:]).path == "glb.version"
    assert refused(glb[:8] + struct.pack("<I", len(glb) + 4) + glb[12:]).path == "glb.length"
    assert refused(glb + b"\0\0\0\0").path == "glb.length"
    bad_chunk = glb[:12] + struct.pack("<I", 1 << 30) + glb[16:]
    assert refused(bad_chunk).path == "glb.chunks[0].chunkLength"
    bin_first = glb[:16] + struct.pack("<I", 0x004E4942) + glb[20:]
    assert refused(bin_first).path == "glb.chunks[0].chunkType"


def test_json_rules() -> None:
    assert refused(glb_from_json({"asset": {"version": "2.0"}})[:-3] + b"\xff\xfe\xfd").path in (
        "glb.length",
        "glb.json",
    )
    assert refused(b'{"asset": {"version": "2.0"}, "x": NaN}').path == "json"
    assert refused(b"[1, 2]").path == "json"
    assert refused(b"{not json").path == "json"
    assert refused(b"[" * 100000 + b"]" * 100000).path == "json"
    assert refused(b'{"scenes": []}').path == "asset"
    assert refused(b'{"asset": {"version": "1.0"}}').path == "asset.version"


@pytest.mark.parametrize(
    "uri",
    [
        "http://example.com/a.bin",
        "https://x/y.bin",
        "file:///etc/passwd",
        "a.bin",
        "/etc/passwd",
        "../../secret.bin",
    ],
)
def test_external_buffer_uris_are_refused(uri: str) -> None:
    b = quad()
    doc = json.loads(b.gltf())
    doc["buffers"][0]["uri"] = uri
    err = refused(json.dumps(doc).encode())
    assert err.path == "buffers[0].uri" and "external URIs" in err.message


def test_external_image_uri_is_refused_even_with_a_valid_buffer() -> None:
    b = quad(texture=True)
    del b.doc["images"][0]["bufferView"]
    b.doc["images"][0]["uri"] = "https://example.com/t.png"
    assert refused(b).path == "images[0].uri"


def test_relative_uris_are_read_through_resolve_only() -> None:
    b = quad()
    doc = json.loads(b.gltf())
    doc["buffers"][0]["uri"] = "scene.bin"
    data = json.dumps(doc).encode()
    seen = []
    scene = import_gltf(data, resolve=lambda u: seen.append(u) or bytes(b.bin))
    assert seen == ["scene.bin"] and scene.triangle_count == 2
    doc["buffers"][0]["uri"] = "http://example.com/scene.bin"
    assert refused(json.dumps(doc).encode(), resolve=lambda u: bytes(b.bin)).path == (
        "buffers[0].uri"
    )


def test_malformed_data_uri() -> None:
    doc = json.loads(quad().gltf())
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@@"
    assert refused(json.dumps(doc).encode()).path == "buffers[0].uri"


def test_buffer_shorter_than_its_byte_length() -> None:
    b = quad()
    doc = json.loads(b.glb()[20 : 20 + struct.unpack("<I", b.glb()[12:16])[0]])
    doc["buffers"][0]["byteLength"] = len(b.bin) + 100
    assert refused(glb_from_json(doc, bytes(b.bin))).path == "buffers[0].byteLength"


# -- bufferViews and accessors -----------------------------------------------------------
def test_buffer_view_past_its_buffer() -> None:
    b = quad()
    b.doc["bufferViews"][0]["byteLength"] = len(b.bin) * 2
    assert refused(b).path == "bufferViews[0]"


def test_byte_stride_rules() -> None:
    b = quad()
    b.doc["bufferViews"][0]["byteStride"] = 6
    assert refused(b).path == "bufferViews[0].byteStride"
    b.doc["bufferViews"][0]["byteStride"] = 8  # smaller than a VEC3 float (12)
    assert refused(b).path == "accessors[0]"


def test_accessor_past_its_buffer_view() -> None:
    b = quad()
    b.doc["accessors"][0]["count"] = 5
    assert refused(b).path == "accessors[0]"
    b.doc["accessors"][0]["count"] = 4
    b.doc["accessors"][0]["byteOffset"] = 4
    assert refused(b).path == "accessors[0]"
    b.doc["accessors"][0]["byteOffset"] = 2
    assert refused(b).path == "accessors[0].byteOffset"


def test_accessor_field_types() -> None:
    for key, value, path in (
        ("componentType", 5124, "accessors[0].componentType"),
        ("type", "VEC7", "accessors[0].type"),
        ("count", "4", "accessors[0].count"),
        ("count", 0, "accessors[0].count"),
        ("count", True, "accessors[0].count"),
    ):
        b = quad()
        b.doc["accessors"][0][key] = value
        assert refused(b).path == path, key


def test_nan_positions() -> None:
    b = quad()
    nan = struct.pack("<f", float("nan"))
    off = b.doc["bufferViews"][0]["byteOffset"]
    b.bin[off : off + 4] = nan
    assert refused(b).path == "accessors[0]"


def test_index_at_or_beyond_the_vertex_count() -> None:
    b = GltfBuilder()
    pos, _, _ = quad_arrays()
    b.add_node(mesh=b.add_mesh([b.primitive(pos, np.array([0, 1, 4]))]))
    err = refused(b)
    assert err.path == "meshes[0].primitives[0].indices" and "4" in err.message


def test_index_accessor_must_be_unsigned_scalar() -> None:
    b = quad()
    b.doc["meshes"][0]["primitives"][0]["indices"] = 0  # the float POSITION accessor
    assert refused(b).path == "meshes[0].primitives[0].indices"


def test_attribute_counts_must_match() -> None:
    b = quad()
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = b.add_accessor(
        np.zeros((3, 3), np.float32)
    )
    assert refused(b).path == "meshes[0].primitives[0].attributes.NORMAL"
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 1  # the VEC2 uv accessor
    assert refused(b).path == "meshes[0].primitives[0].attributes.NORMAL"


def test_primitive_rules() -> None:
    b = quad()
    b.doc["meshes"][0]["primitives"][0]["mode"] = 9
    assert refused(b).path == "meshes[0].primitives[0].mode"
    b = quad()
    del b.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    assert refused(b).path == "meshes[0].primitives[0].attributes"
    b = quad()
    b.doc["meshes"][0]["primitives"] = []
    assert refused(b).path == "meshes[0].primitives"


def sparse_quad(indices: list[int]) -> GltfBuilder:
    b = quad()
    view = b.add_buffer_view(np.array(indices, np.uint16).tobytes())
    vals = b.add_buffer_view(np.zeros((len(indices), 3), np.float32).tobytes())
    b.doc["accessors"][0]["sparse"] = {
        "count": len(indices),
        "indices": {"bufferView": view, "componentType": 5123},
        "values": {"bufferView": vals},
    }
    return b


def test_sparse_rules() -> None:
    assert import_gltf(sparse_quad([1, 2]).glb()).triangle_count == 2
    assert refused(sparse_quad([2, 1])).path == "accessors[0].sparse.indices"
    assert refused(sparse_quad([1, 4])).path == "accessors[0].sparse.indices"
    assert refused(sparse_quad([0, 1, 2, 3, 3])).path == "accessors[0].sparse.count"
    b = sparse_quad([1, 2])
    b.doc["accessors"][0]["sparse"]["indices"]["componentType"] = 5126
    assert refused(b).path == "accessors[0].sparse.indices.componentType"


def test_index_references_out_of_range() -> None:
    for edit, path in (
        (lambda d: d["nodes"][0].update(mesh=3), "nodes[0].mesh"),
        (
            lambda d: d["meshes"][0]["primitives"][0].update(material=2),
            "meshes[0].primitives[0].material",
        ),
        (lambda d: d["accessors"][0].update(bufferView=99), "accessors[0].bufferView"),
        (lambda d: d["bufferViews"][0].update(buffer=-1), "bufferViews[0].buffer"),
        (
            lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=1.5),
            "meshes[0].primitives[0].attributes.POSITION",
        ),
    ):
        b = quad()
        edit(b.doc)
        assert refused(b).path == path


# -- nodes and scenes ------------------------------------------------------------------------
def test_node_cycles_and_shared_children_are_refused() -> None:
    b = quad()
    b.doc["nodes"] += [{"children": [2]}, {"children": [1]}]
    b.doc["scenes"] = [{"nodes": [0]}]
    assert "cycle" in refused(b).message
    b = quad()
    b.doc["nodes"][0]["children"] = [0]
    assert refused(b).path == "nodes[0].children[0]"
    b = quad()
    b.doc["nodes"] += [{"children": [0]}, {"children": [0]}]
    assert refused(b).path == "nodes[2].children[0]"


def test_scene_rules() -> None:
    b = quad()
    b.doc["scenes"] = [{"nodes": [0]}]
    b.doc["scene"] = 3
    assert refused(b).path == "scene"
    b.doc["scene"] = 0
    assert refused(b, scene=1).path == "scene"
    b.doc["nodes"].append({"children": [0]})
    b.doc["scenes"] = [{"nodes": [0, 1]}]
    assert refused(b).path == "scenes[0].nodes[0]"  # not a root node


def test_node_transform_rules() -> None:
    b = quad()
    b.doc["nodes"][0].update(matrix=list(np.eye(4).ravel()), translation=[1, 0, 0])
    assert refused(b).path == "nodes[0]"
    b = quad()
    b.doc["nodes"][0]["rotation"] = [0, 0, 0, 0]
    assert refused(b).path == "nodes[0].rotation"
    b = quad()
    b.doc["nodes"][0]["translation"] = [0, 0]
    assert refused(b).path == "nodes[0].translation"
    b = quad()
    b.doc["nodes"][0]["scale"] = [1, "2", 1]
    assert refused(b).path == "nodes[0].scale[1]"
    b = quad()
    b.doc["nodes"][0]["matrix"] = [1.0] * 16
    assert refused(b).path == "nodes[0].matrix"


def test_triangles_are_counted_before_anything_is_read() -> None:
    b = quad()
    mesh = b.doc["nodes"][0]["mesh"]
    b.doc["nodes"] = [{"mesh": mesh, "translation": [i, 0, 0]} for i in range(6)]
    b.doc["scenes"] = [{"nodes": list(range(6))}]
    # Break the data: the count alone must refuse the file, before any read.
    b.doc["bufferViews"][0]["byteLength"] = 10**9
    err = refused(b, limits=RenderLimits(max_triangles=11))
    assert err.path == "scenes[0]" and "MAX_TRIANGLES" in err.message
    with pytest.raises(GltfError) as info_err:
        inspect_gltf(b.glb(), limits=RenderLimits(max_triangles=11))
    assert info_err.value.path == "scenes[0]"


def test_accessor_without_data_is_bounded() -> None:
    b = quad()
    b.doc["accessors"].append({"componentType": 5126, "count": 10**12, "type": "VEC3"})
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = len(b.doc["accessors"]) - 1
    assert refused(b, limits=RenderLimits(max_triangles=1000)).path == "accessors[3].count"


# -- materials, textures, images ------------------------------------------------------------
def test_material_rules() -> None:
    for edit, path in (
        (lambda m: m.update(alphaMode="ADD"), "materials[0].alphaMode"),
        (
            lambda m: m["pbrMetallicRoughness"].update(baseColorFactor=[1, 1, -2, 1]),
            "materials[0].pbrMetallicRoughness.baseColorFactor[2]",
        ),
        (
            lambda m: m["pbrMetallicRoughness"].update(metallicFactor=-0.1),
            "materials[0].pbrMetallicRoughness.metallicFactor",
        ),
        (lambda m: m.update(emissiveFactor=[1, 1]), "materials[0].emissiveFactor"),
        (lambda m: m.update(doubleSided="yes"), "materials[0].doubleSided"),
        (
            lambda m: m["pbrMetallicRoughness"]["baseColorTexture"].update(index=7),
            "materials[0].pbrMetallicRoughness.baseColorTexture.index",
        ),
        (
            lambda m: m.update(occlusionTexture={"index": 0, "strength": 2}),
            "materials[0].occlusionTexture.strength",
        ),
        (
            lambda m: m.update(
                extensions={"KHR_materials_emissive_strength": {"emissiveStrength": -1}}
            ),
            "materials[0].extensions.KHR_materials_emissive_strength.emissiveStrength",
        ),
    ):
        b = quad(texture=True)
        edit(b.doc["materials"][0])
        assert refused(b).path == path


def test_texture_transform_rules() -> None:
    b = quad(texture=True)
    b.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = {
        "KHR_texture_transform": {"scale": [1, 12345.5]}
    }
    finished = {**b._finish(), "buffers": [{"byteLength": len(b.bin)}]}
    doc = json.dumps(finished).replace("12345.5", "1e999").encode()  # parses as infinity
    assert import_gltf(glb_from_json(doc.replace(b"1e999", b"2"), bytes(b.bin))).items
    assert refused(glb_from_json(doc, bytes(b.bin))).path == (
        "materials[0].pbrMetallicRoughness.baseColorTexture.extensions."
        "KHR_texture_transform.scale[1]"
    )


def test_sampler_rules() -> None:
    b = quad(texture=True)
    b.doc["samplers"][0]["wrapS"] = 1234
    assert refused(b).path == "samplers[0].wrapS"
    b = quad(texture=True)
    b.doc["samplers"][0]["magFilter"] = 9987  # a min filter
    assert refused(b).path == "samplers[0].magFilter"


def test_texture_without_source() -> None:
    b = quad(texture=True)
    del b.doc["textures"][0]["source"]
    assert refused(b).path == "textures[0]"


def test_basisu_without_fallback_names_the_extension() -> None:
    b = quad(texture=True)
    b.use_extension("KHR_texture_basisu", required=True)
    b.doc["textures"][0] = {"extensions": {"KHR_texture_basisu": {}}}  # no KTX2 source
    err = refused(b)
    assert err.path == "textures[0].extensions.KHR_texture_basisu"
    assert "fallback" in err.message
    # With a PNG fallback in `source`, the fallback is used (KTX2 decoding:
    # test_import_basisu.py).
    b.doc["textures"][0]["source"] = 0
    assert len(import_gltf(b.glb()).images) == 1


def test_corrupt_image() -> None:
    b = quad(texture=True)
    view = b.doc["images"][0]["bufferView"]
    off = b.doc["bufferViews"][view]["byteOffset"]
    b.bin[off + 20 : off + 40] = b"\xff" * 20
    assert refused(b).path == "images[0]"
    b = quad(texture=True)
    b.doc["images"][0]["bufferView"] = b.add_buffer_view(b"GIF89a" + b"\0" * 30)
    assert refused(b).path == "images[0]"  # GIF is not a glTF image format


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height, with a few bytes of image data: a
    decompression bomb's shape, without its memory."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + chunk(b"IEND", b"")
    )


def test_texture_dimensions_are_checked_before_decoding() -> None:
    b = quad(texture=True)
    b.doc["images"][0]["bufferView"] = b.add_buffer_view(png_header_only(100_000, 100_000))
    err = refused(b)
    assert err.path == "images[0]" and "MAX_TEXTURE_PIXELS" in err.message
    b = quad(texture=True)  # a real 4x4 image against a limit of 15 texels
    assert refused(b, limits=RenderLimits(max_texture_pixels=15)).path == "images[0]"
    assert import_gltf(b.glb(), limits=RenderLimits(max_texture_pixels=16)).images


def test_inspect_checks_images_no_scene_uses() -> None:
    b = quad()
    b.add_image(png_header_only(100_000, 100_000))
    assert import_gltf(b.glb()).triangle_count == 2
    with pytest.raises(GltfError) as err:
        inspect_gltf(b.glb())
    assert err.value.path == "images[0]"


# -- extensions -------------------------------------------------------------------------
def test_unknown_required_extension_is_named() -> None:
    b = quad()
    b.use_extension("KHR_lights_punctual", required=True)
    b.use_extension("EXT_future_thing", required=True)
    err = refused(b)
    assert err.path == "extensionsRequired[1]" and "EXT_future_thing" in err.message


def test_extension_only_used_is_a_warning_saying_what_is_approximated() -> None:
    b = quad()
    for name in ("KHR_materials_iridescence", "KHR_materials_transmission", "EXT_future_thing"):
        b.use_extension(name)
    warnings = import_gltf(b.glb()).warnings
    assert any("iridescence" in w and "ignored" in w for w in warnings)
    assert any("transmission" in w for w in warnings)
    assert any("EXT_future_thing" in w for w in warnings)


def test_light_rules() -> None:
    b = quad()
    b.add_light("spot", node=0, inner_cone_angle=0.8, outer_cone_angle=0.5)
    assert refused(b).path == "extensions.KHR_lights_punctual.lights[0].spot"
    b = quad()
    b.add_light("area", node=0)
    assert refused(b).path == "extensions.KHR_lights_punctual.lights[0].type"
    b = quad()
    b.add_light("point", node=0, range=0.0)
    assert refused(b).path == "extensions.KHR_lights_punctual.lights[0].range"
    b = quad()
    b.add_light("point", node=0)
    b.doc["nodes"][0]["extensions"]["KHR_lights_punctual"]["light"] = 4
    assert refused(b).path == "nodes[0].extensions.KHR_lights_punctual.light"
    b = quad()
    b.add_light("point", node=0, intensity=-1.0)
    assert refused(b).path == "extensions.KHR_lights_punctual.lights[0].intensity"


def meshopt_quad(fallback: bytes | None) -> GltfBuilder:
    b = quad()
    view = b.doc["accessors"][0]["bufferView"]
    bv = b.doc["bufferViews"][view]
    b.use_extension("EXT_meshopt_compression", required=True)
    bv["extensions"] = {
        "EXT_meshopt_compression": {
            "buffer": 0,
            "byteOffset": 0,
            "byteLength": 8,
            "byteStride": 12,
            "count": 4,
            "mode": "ATTRIBUTES",
        }
    }
    if fallback is None:
        b.doc["buffers"] = [
            {"byteLength": len(b.bin)},
            {
                "byteLength": bv["byteLength"],
                "extensions": {"EXT_meshopt_compression": {"fallback": True}},
            },
        ]
        bv.update(buffer=1, byteOffset=0)
    return b


def test_meshopt_that_does_not_decode() -> None:
    b = meshopt_quad(fallback=None)
    doc = b._finish()
    doc["buffers"][0]["byteLength"] = len(b.bin)
    err = refused(glb_from_json(doc, bytes(b.bin)))
    assert err.path == "bufferViews[0].extensions.EXT_meshopt_compression"
    assert "EXT_meshopt_compression" in err.message
    # With the data in the view's own buffer, that fallback is used, with a warning.
    scene = import_gltf(meshopt_quad(fallback=b"").glb())
    assert scene.triangle_count == 2 and any("fallback" in w for w in scene.warnings)


def test_corrupt_draco() -> None:
    b = quad()
    prim = b.doc["meshes"][0]["primitives"][0]
    b.use_extension("KHR_draco_mesh_compression", required=True)
    prim["extensions"] = {
        "KHR_draco_mesh_compression": {
            "bufferView": b.add_buffer_view(b"DRACO\x02\x02" + b"\x01" * 40),
            "attributes": {"POSITION": 0},
        }
    }
    assert refused(b).path == "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression"


def test_positions_that_overflow_in_world_space() -> None:
    b = quad()
    b.doc["nodes"][0]["scale"] = [1e38, 1e38, 1e38]
    b.doc["nodes"].append({"children": [0], "scale": [1e10, 1, 1]})
    assert refused(b).path == "nodes[0]"


def scaled_chain(depth: int, scale: float) -> GltfBuilder:
    """`depth` nodes, each scaling by `scale` and drawing a quad: nodes[0] is the deepest."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    mesh = b.add_mesh([b.primitive(pos, idx, uv0=uv)])
    child: int | None = None
    for d in range(depth):
        child = b.add_node(
            mesh=mesh,
            children=None if child is None else [child],
            scale=(scale, scale, scale),
            root=d == depth - 1,
        )
    return b


@pytest.mark.parametrize("depth", [300, 1100])
def test_chains_whose_transforms_overflow_are_refused_naming_a_node(depth: int) -> None:
    # 10**308 is a double, 10**309 is not: the node 309 levels down has an infinite world
    # matrix, and deeper ones NaN (inf x 0). Float32 positions overflow at 10**39 already.
    assert np.isfinite(float("1e308")) and float("1e309") == np.inf
    err = refused(scaled_chain(depth, 10.0))
    assert err.path.startswith("nodes[") and "overflow" in err.message
    first_infinite = depth - 309  # nodes[i] sits depth - i levels down
    if first_infinite >= 0:
        assert err.path == f"nodes[{first_infinite}]"
        assert "not finite" in err.message
    with pytest.raises(GltfError):
        inspect_gltf(scaled_chain(depth, 10.0).glb())


def test_draco_data_must_agree_with_its_accessors() -> None:
    glb = draco_grid_glb()
    n = struct.unpack_from("<I", glb, 12)[0]
    draco_doc, draco_body = json.loads(glb[20 : 20 + n]), glb[28 + n :]
    assert import_gltf(glb_from_json(draco_doc, draco_body)).triangle_count == 98
    for edit, path in (
        (lambda d: d["accessors"][2].update(count=3), "meshes[0].primitives[0].indices"),
        (
            lambda d: d["accessors"][0].update(count=10),
            "meshes[0].primitives[0].attributes.POSITION",
        ),
        (
            lambda d: d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"][
                "attributes"
            ].update(
                POSITION=d["meshes"][0]["primitives"][0]["extensions"][
                    "KHR_draco_mesh_compression"
                ]["attributes"]["TEXCOORD_0"]
            ),
            "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression.attributes.POSITION",
        ),
        (lambda d: d["meshes"][0]["primitives"][0].update(mode=5), "meshes[0].primitives[0].mode"),
    ):
        doc = json.loads(json.dumps(draco_doc))
        edit(doc)
        assert refused(glb_from_json(doc, draco_body)).path == path


def test_factors_above_one_are_clamped_with_a_warning() -> None:
    b = quad(texture=True)
    b.doc["materials"][0]["pbrMetallicRoughness"].update(baseColorFactor=[1.2, 0.5, 1, 1])
    b.doc["materials"][0]["emissiveFactor"] = [3, 0, 0]
    scene = import_gltf(b.glb())
    m = scene.materials[0]
    assert m.base_color == (1.0, 0.5, 1.0, 1.0) and m.emissive == (1.0, 0.0, 0.0)
    assert "materials[0].pbrMetallicRoughness.baseColorFactor: values above 1 clamped to 1" in (
        scene.warnings
    )


def test_all_images_together_are_bounded_before_decoding() -> None:
    b = quad(texture=True)  # images[0] is 4x4
    for _ in range(2):
        b.add_texture(b.add_image(np.zeros((4, 4, 4), np.uint8)))
    b.doc["materials"][0]["emissiveTexture"] = {"index": 1}
    b.doc["materials"][0]["occlusionTexture"] = {"index": 2}
    assert len(import_gltf(b.glb(), limits=RenderLimits(max_total_texture_pixels=48)).images) == 3
    err = refused(b, limits=RenderLimits(max_total_texture_pixels=47))
    assert err.message.endswith("(MAX_TOTAL_TEXTURE_PIXELS, all images together)")
    assert err.path.startswith("images[")


def test_gpu_instancing_rules() -> None:
    def instanced_quad() -> GltfBuilder:
        b = quad()
        b.add_instancing(0, translation=np.zeros((3, 3)), scale=np.ones((3, 3)))
        b.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["ROTATION"] = (
            b.add_accessor(np.tile(np.float32([0, 0, 0, 1]), (3, 1)))
        )
        return b

    b = instanced_quad()
    assert refused(b, limits=RenderLimits(max_triangles=5)).path == "scenes[0]"  # 3 x 2
    attrs = b.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
    path = "nodes[0].extensions.EXT_mesh_gpu_instancing.attributes"
    b.doc["accessors"][attrs["SCALE"]]["count"] = 2
    assert refused(b).path == path
    b = instanced_quad()
    attrs = b.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
    attrs["ROTATION"] = attrs["SCALE"]
    assert refused(b).path == f"{path}.ROTATION"
    b.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"] = []
    assert refused(b).path == path


# -- issue 23: what costs is bounded before it is paid -------------------------------------
def test_draw_items_count_primitives_times_instances_before_anything_is_read() -> None:
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    mesh = b.add_mesh([b.primitive(pos, idx, uv0=uv) for _ in range(3)])
    b.add_node(mesh=mesh, root=True)
    b.add_node(mesh=mesh, root=True)  # 2 nodes x 3 primitives
    assert len(import_gltf(b.glb(), limits=RenderLimits(max_draw_items=6)).items) == 6
    err = refused(b, limits=RenderLimits(max_draw_items=5))
    assert err.path == "scenes[0]" and "(MAX_DRAW_ITEMS), at nodes[1]" in err.message
    b.add_instancing(1, translation=np.zeros((4, 3)))  # now 3 + 4 x 3
    assert refused(b, limits=RenderLimits(max_draw_items=14)).path == "scenes[0]"
    assert len(import_gltf(b.glb(), limits=RenderLimits(max_draw_items=15)).items) == 15


def test_nodes_are_bounded_before_the_hierarchy_is_walked() -> None:
    b = quad()
    for _ in range(3):
        b.add_node()
    assert import_gltf(b.glb(), limits=RenderLimits(max_nodes=4)).triangle_count == 2
    err = refused(b, limits=RenderLimits(max_nodes=3))
    assert err.path == "nodes" and err.message == "4 nodes: more than 3 (MAX_NODES)"


def test_the_default_limits_refuse_the_costly_files_of_the_attack_run() -> None:
    """With the default limits each is refused from counts and headers alone."""
    for data in costly_files().values():
        err = refused(data)
        assert err.path == "scenes[0]" and "MAX_DRAW_ITEMS" in err.message


def test_the_texture_budget_is_checked_from_all_headers_before_decoding() -> None:
    """Three images whose headers say 8192 x 4096 (none could be decoded): the budget
    (8192 x 8192 texels by default) is passed at images[2], found before any decoding."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    slots = ("base_color_texture", "emissive_texture", "occlusion_texture")
    textures = {
        slot: b.tex(b.add_texture(b.add_image(png_header_only(8192, 4096)))) for slot in slots
    }
    mat = b.add_material(**textures)
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)]))
    err = refused(b)
    assert err.path == "images[2]" and "MAX_TOTAL_TEXTURE_PIXELS" in err.message
    assert "texture budget of 67108864" in err.message
