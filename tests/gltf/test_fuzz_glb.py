"""Generated fuzzing of GLB structure: whatever the bytes, only GltfError comes out."""

from __future__ import annotations

import json
import re
import struct
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from renderer.gltf import GltfError, import_gltf, inspect_gltf
from renderer.limits import RenderLimits
from tests.gltf.builder import TRIANGLE_STRIP, GltfBuilder, glb_from_json, quad_arrays

LIMITS = RenderLimits(max_triangles=10_000, max_texture_pixels=4096)
FUZZ = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


def base_file() -> tuple[dict[str, Any], bytes]:
    b = GltfBuilder()
    img = np.zeros((8, 8, 4), np.uint8)
    img[::2] = 255
    tex = b.add_texture(b.add_image(img), b.add_sampler(wrap_s=33648))
    mat = b.add_material(
        base_color_texture=b.tex(tex, transform={"offset": [0.1, 0.2], "rotation": 0.3}),
        normal_texture=b.tex(tex),
        alpha_mode="MASK",
    )
    pos, uv, idx = quad_arrays()
    strip = b.primitive(pos[[0, 1, 3, 2]], uv0=uv, mode=TRIANGLE_STRIP, material=mat)
    quad = b.primitive(pos, idx, uv0=uv, normals=np.tile([0, 0, 1], (4, 1)), colors=np.ones((4, 3)))
    mesh = b.add_mesh([quad, strip])
    child = b.add_node(mesh=mesh, translation=(0, 0, -2), scale=(-1, 1, 1))
    b.add_node(children=[child], rotation=(0, 0.6, 0, 0.8), root=True)
    b.add_light("spot", node=child, intensity=5.0)
    b.add_instancing(
        b.add_node(mesh=mesh, root=True),
        translation=np.array([[0, 1, 0], [0, 2, 0]]),
        rotation=np.array([[0, 0, 0, 127], [0, 90, 0, 90]], np.int8),
    )
    sparse_view = b.add_buffer_view(np.array([2], np.uint32).tobytes())
    value_view = b.add_buffer_view(np.array([0.5, 0.5, 0], np.float32).tobytes())
    b.doc["accessors"][0]["sparse"] = {
        "count": 1,
        "indices": {"bufferView": sparse_view, "componentType": 5125},
        "values": {"bufferView": value_view},
    }
    doc = b._finish()
    doc["buffers"] = [{"byteLength": len(b.bin)}]
    return doc, bytes(b.bin)


DOC, BODY = base_file()
GLB = glb_from_json(DOC, BODY)


def only_gltf_errors(data: bytes) -> None:
    for call in (
        lambda: import_gltf(data, limits=LIMITS),
        lambda: inspect_gltf(data, limits=LIMITS),
    ):
        try:
            call()
        except GltfError as exc:
            assert exc.path and exc.message
            assert not ADDRESS.search(exc.message), exc.message  # a library's repr of a buffer


ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")
SIGNATURES = [b"", b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"RIFF\0\0\0\0WEBPVP8 ", b"GIF89a"]


@FUZZ
@given(st.sampled_from(SIGNATURES), st.binary(max_size=64))
def test_image_bytes(signature: bytes, tail: bytes) -> None:
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    tex = b.add_texture(b.add_image(signature + tail), b.add_sampler())
    mat = b.add_material(base_color_texture=b.tex(tex))
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)]))
    only_gltf_errors(b.glb())


def test_the_base_file_is_valid() -> None:
    assert import_gltf(GLB, limits=LIMITS).triangle_count == 12  # 4 + 2 instances x 4


@FUZZ
@given(
    st.lists(st.tuples(st.integers(0, 63), st.integers(0, 255)), min_size=1, max_size=6),
    st.integers(0, len(GLB)),
)
def test_mutated_headers_and_truncation(edits: list[tuple[int, int]], cut: int) -> None:
    data = bytearray(GLB[:cut] if cut > 12 else GLB)
    for pos, value in edits:
        if pos < len(data):
            data[pos] = value
    only_gltf_errors(bytes(data))


@FUZZ
@given(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1), st.sampled_from([8, 12, 16]))
def test_chunk_lengths_and_types(length: int, kind: int, where: int) -> None:
    data = bytearray(GLB)
    json_len = struct.unpack_from("<I", data, 12)[0]
    at = where if where != 16 else 20 + json_len  # total length, JSON chunk, BIN chunk length
    data[at : at + 4] = struct.pack("<I", length)
    if where == 12:
        data[16:20] = struct.pack("<I", kind)
    only_gltf_errors(bytes(data))


def _paths(value: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path] if path else []
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, (*path, i))
    return out


PATHS = _paths(DOC)
NUMBERS = st.one_of(
    st.integers(-(2**40), 2**40),
    st.sampled_from([0, 1, -1, 2**31, 2**32 - 1, 2**63, 5120, 5121, 5123, 5125, 5126, 4, 252]),
    st.floats(allow_nan=False, allow_infinity=False),
)
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), NUMBERS, st.text(max_size=8)),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        doc = doc[key]
    doc[path[-1]] = value


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(PATHS), JSON_VALUES), min_size=1, max_size=3))
def test_json_fields(edits: list[tuple[tuple[Any, ...], Any]]) -> None:
    doc = json.loads(json.dumps(DOC))
    for path, value in edits:
        try:
            _set(doc, path, value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit replaced the container
    only_gltf_errors(glb_from_json(doc, BODY))


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        doc = doc[key]
    return doc


NUMERIC_PATHS = [
    p
    for p in PATHS
    if p[0] in ("accessors", "bufferViews", "buffers") and isinstance(_get(DOC, p), int | float)
]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(NUMERIC_PATHS), NUMBERS), min_size=1, max_size=4))
def test_accessor_and_buffer_view_numbers(edits: list[tuple[tuple[Any, ...], Any]]) -> None:
    doc = json.loads(json.dumps(DOC))
    for path, value in edits:
        _set(doc, path, value)
    only_gltf_errors(glb_from_json(doc, BODY))


@FUZZ
@given(st.binary(max_size=len(BODY)), st.integers(0, len(BODY)))
def test_binary_chunk_contents(noise: bytes, at: int) -> None:
    body = bytearray(BODY)
    body[at : at + len(noise)] = noise
    only_gltf_errors(glb_from_json(DOC, bytes(body[: len(BODY)])))
