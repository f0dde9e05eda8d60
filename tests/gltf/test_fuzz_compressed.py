"""Fuzzing the compressed streams (meshopt, Draco and Basis Universal decoders see hostile
bytes): only GltfError or a valid scene may come out, and the process survives."""

from __future__ import annotations

import json
import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from renderer.gltf import GltfError, import_gltf
from renderer.limits import RenderLimits
from tests.gltf.builder import draco_grid_glb, glb_from_json
from tests.gltf.ktx2_textures import VARIANTS, basisu_quad, quadrant_ktx2
from tests.gltf.samples import sample

LIMITS = RenderLimits(max_triangles=10_000)
FUZZ = settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


def split(glb: bytes) -> tuple[dict, bytes]:
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    return doc, glb[28 + n :]


MESHOPT_DOC, MESHOPT_BODY = split(sample("BoxMeshopt")[0])
DRACO_DOC, DRACO_BODY = split(draco_grid_glb())


def survives(doc: dict, body: bytes) -> None:
    try:
        import_gltf(glb_from_json(doc, body), limits=LIMITS)
    except GltfError as exc:
        assert exc.path


def test_the_base_files_import() -> None:
    assert import_gltf(glb_from_json(MESHOPT_DOC, MESHOPT_BODY)).triangle_count == 12
    assert import_gltf(glb_from_json(DRACO_DOC, DRACO_BODY)).triangle_count == 98


NOISE = st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8)


def _noisy(body: bytes, edits: list[tuple[int, int]], cut: int | None) -> bytes:
    out = bytearray(body)
    for at, value in edits:
        out[at % len(out)] = value
    return bytes(out[:cut]) if cut is not None else bytes(out)


@FUZZ
@given(NOISE, st.none() | st.integers(0, len(MESHOPT_BODY)))
def test_meshopt_streams(edits: list[tuple[int, int]], cut: int | None) -> None:
    survives(MESHOPT_DOC, _noisy(MESHOPT_BODY, edits, cut))


@FUZZ
@given(
    st.sampled_from(["count", "byteStride", "byteLength", "byteOffset", "mode", "filter"]),
    st.integers(0, 2),
    st.one_of(
        st.integers(-5, 2**33),
        st.sampled_from(["OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", "INDICES"]),
    ),
)
def test_meshopt_fields(field: str, view: int, value: int | str) -> None:
    doc = json.loads(json.dumps(MESHOPT_DOC))
    doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"][field] = value
    survives(doc, MESHOPT_BODY)


@FUZZ
@given(NOISE, st.none() | st.integers(0, len(DRACO_BODY)))
def test_draco_streams(edits: list[tuple[int, int]], cut: int | None) -> None:
    survives(DRACO_DOC, _noisy(DRACO_BODY, edits, cut))


@FUZZ
@given(st.sampled_from(list(VARIANTS)), NOISE, st.none() | st.integers(1, 4000))
def test_ktx2_images(variant: str, edits: list[tuple[int, int]], cut: int | None) -> None:
    """A hostile KTX2 (header, DFD, key/value data, BasisLZ or zstd payload): the only
    refusal is one naming the image; nothing else in the file is touched."""
    try:
        import_gltf(basisu_quad(_noisy(quadrant_ktx2(variant), edits, cut)).glb())
    except GltfError as exc:
        assert exc.path == "images[0]", exc


def test_filters_with_a_stride_the_decoder_cannot_take_are_refused() -> None:
    # The C filter only asserts its stride: QUATERNION on 4-byte normals would write 8 bytes
    # per vertex into a 4-byte-per-vertex buffer (found by the fuzzing above).
    for view, filt in ((0, "QUATERNION"), (2, "EXPONENTIAL")):  # 2 holds indices
        doc = json.loads(json.dumps(MESHOPT_DOC))
        doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]["filter"] = filt
        try:
            import_gltf(glb_from_json(doc, MESHOPT_BODY))
        except GltfError as exc:
            assert exc.path == f"bufferViews[{view}].extensions.EXT_meshopt_compression"
        else:
            raise AssertionError(f"{filt} on bufferViews[{view}] was accepted")
