"""An ImportedScene on the GPU: one vertex and index buffer, its textures and samplers, and
the draw ranges, made once and kept in a byte-bounded LRU (`SceneCache`) between renders.

Opaque and masked items are merged per material (one draw each, single-sided ones with
back faces culled); blended items keep a range each, to be sorted back to front per face.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

import moderngl
import numpy as np

from ..gltf.bake import column_bounds
from ..gltf.model import DrawItem, ImportedScene, MaterialData
from ..ibl.sheen import sheen_lut
from .chunks import DEFAULT_CHUNK_TRIANGLES, Chunks, split
from .gl_samplers import GLSampler
from .gltf_shaders import FLOATS_PER_VERTEX, SRGB_SLOTS, Variant, material_textures, variant

GL_SRGB8_ALPHA8 = 0x8C43
GL_RGBA8 = 0x8058


@dataclass(frozen=True)
class DrawRange:
    first: int  # first index
    count: int  # indices
    material: int
    lo: np.ndarray  # world bounds of what the range draws
    hi: np.ndarray
    # The items it is made of, back to back: (first, count) and their corners (k, 8, 3)
    # (shadow_gltf groups casters by item).
    parts: tuple[tuple[int, int], ...] = ()
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 8, 3)))
    chunks: Chunks | None = None  # the items' chunks (chunks.py), what a face culls

    def runs(self, eye: np.ndarray, planes: np.ndarray) -> list[tuple[int, int]]:
        """(first, count) of the runs of consecutive chunks not wholly outside one of the
        frustum's side `planes` (4, 3: inward normals through the eye)."""
        if self.chunks is None:
            return [(self.first, self.count)]
        return self.chunks.runs(eye, planes)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    def nearness(self, eye: np.ndarray) -> float:
        """Distance from the eye to the bounding box (0 inside it)."""
        return float(np.linalg.norm(np.maximum(np.maximum(self.lo - eye, eye - self.hi), 0.0)))


@dataclass
class GpuScene:
    vbo: moderngl.Buffer
    ibo: moderngl.Buffer
    materials: list[MaterialData]
    variants: list[Variant]
    opaque: list[DrawRange]  # OPAQUE and MASK, one per material
    blend: list[DrawRange]  # BLEND, one per item
    textures: dict[tuple[int, bool], moderngl.Texture]  # (image, sRGB)
    samplers: dict[object, GLSampler]
    imported: ImportedScene
    nbytes: int
    upload_ms: float = 0.0
    sheen_table: moderngl.Texture | None = None  # when a material has a sheen

    def release(self) -> None:
        if self.sheen_table is not None:
            self.sheen_table.release()
            self.sheen_table = None
        for tex in self.textures.values():
            tex.release()
        for sampler in self.samplers.values():
            sampler.release()
        self.vbo.release()
        self.ibo.release()
        self.textures.clear()
        self.samplers.clear()


def _vertices(item: DrawItem) -> np.ndarray:
    n = len(item.positions)
    block = np.zeros((n, FLOATS_PER_VERTEX), dtype=np.float32)
    block[:, 0:3] = item.positions
    block[:, 3:6] = item.normals
    if item.tangents is not None:
        block[:, 6:10] = item.tangents
    if item.uv0 is not None:
        block[:, 10:12] = item.uv0
    if item.uv1 is not None:
        block[:, 12:14] = item.uv1
    block[:, 14:18] = item.colors if item.colors is not None else 1.0
    return block


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> list[list[float]]:
    return [[float((lo, hi)[k >> b & 1][b]) for b in range(3)] for k in range(8)]


def _blended(m: MaterialData) -> bool:
    """BLEND, or transmissive (drawn over what is behind it, gltf_draw.py)."""
    return m.alpha_mode == "BLEND" or "TRANSMISSION" in variant(m).layers


def upload(
    ctx: moderngl.Context, scene: ImportedScene, chunk_triangles: int = DEFAULT_CHUNK_TRIANGLES
) -> GpuScene:
    """`chunk_triangles`: the most triangles of one item a face or shadow tile culls as one
    (0: none culled, chunks.DEFAULT_CHUNK_TRIANGLES)."""
    t0 = time.perf_counter()
    items = [it for it in scene.items if it.triangle_count]
    mats = scene.materials
    solid = [it for it in items if not _blended(mats[it.material])]
    blended = [it for it in items if _blended(mats[it.material])]
    by_material: dict[int, list[DrawItem]] = {}
    for it in solid:
        by_material.setdefault(it.material, []).append(it)
    groups = [*by_material.values(), *([it] for it in blended)]
    verts, idx, ranges = [], [], []
    base = first = 0
    for group in groups:
        start = first
        parts, corners, chunks = [], [], []
        for it in group:
            block = _vertices(it)
            verts.append(block)
            idx.append(it.indices.astype(np.uint32) + np.uint32(base))
            parts.append((first, len(it.indices)))
            lo, hi = column_bounds(it.positions)
            corners.append(_box_corners(lo, hi))
            if chunk_triangles > 0:
                chunks.append(split(it.positions, it.indices, first, chunk_triangles, lo, hi))
            base += len(it.positions)
            first += len(it.indices)
        box = np.asarray(corners, dtype=np.float64)
        lo, hi = box.min(axis=(0, 1)), box.max(axis=(0, 1))
        ranges.append(
            DrawRange(
                start,
                first - start,
                group[0].material,
                lo,
                hi,
                tuple(parts),
                box,
                Chunks.join(chunks) if chunks else None,
            )
        )
    vertex_data = np.concatenate(verts) if verts else np.zeros((1, FLOATS_PER_VERTEX), "f4")
    index_data = np.concatenate(idx) if idx else np.zeros(3, np.uint32)
    vbo = ctx.buffer(np.ascontiguousarray(vertex_data))  # no bytes copy of a big array
    ibo = ctx.buffer(np.ascontiguousarray(index_data, dtype=np.uint32))
    gpu = GpuScene(
        vbo,
        ibo,
        mats,
        [variant(m) for m in mats],
        ranges[: len(by_material)],
        ranges[len(by_material) :],
        {},
        {},
        scene,
        vertex_data.nbytes + index_data.nbytes,
    )
    try:
        _upload_textures(ctx, gpu)
    except Exception:
        gpu.release()
        raise
    ctx.finish()
    gpu.upload_ms = (time.perf_counter() - t0) * 1e3
    return gpu


def _upload_textures(ctx: moderngl.Context, gpu: GpuScene) -> None:
    """Each image once per colour space it is used in (sRGB for the colour slots),
    with mipmaps when any sampler that reads it asks for them; one sampler per kind."""
    wants: dict[tuple[int, bool], bool] = {}
    for m in gpu.materials:
        for slot, ref in material_textures(m).items():
            key = (ref.image, slot in SRGB_SLOTS)
            wants[key] = wants.get(key, False) or ref.sampler.mipmaps
            if ref.sampler not in gpu.samplers:
                gpu.samplers[ref.sampler] = GLSampler(ref.sampler)
    if any(v.layers and "SHEEN" in v.layers for v in gpu.variants):
        lut = np.ascontiguousarray(sheen_lut(), dtype=np.float32)
        table = ctx.texture(lut.shape[::-1], 1, lut.tobytes(), dtype="f4")
        table.filter = (moderngl.LINEAR, moderngl.LINEAR)
        table.repeat_x = table.repeat_y = False
        gpu.sheen_table = table
        gpu.nbytes += lut.nbytes
    for (image, srgb), mipmaps in wants.items():
        rgba = np.ascontiguousarray(gpu.imported.images[image], dtype=np.uint8)
        h, w = rgba.shape[:2]
        tex = ctx.texture(
            (w, h), 4, rgba.tobytes(), internal_format=GL_SRGB8_ALPHA8 if srgb else GL_RGBA8
        )
        gpu.textures[(image, srgb)] = tex
        if mipmaps:
            tex.build_mipmaps()
        gpu.nbytes += rgba.nbytes * (4 if mipmaps else 3) // 3


class SceneCache:
    """LRU of uploaded scenes keyed by (scene id, scene index), bounded in bytes; GL
    objects are released on eviction. The scene being drawn is never evicted by its own
    insertion, so a scene bigger than the budget still renders (and goes afterwards).

    A warm-up (`warm`, after an upload) is speculative, so it only uses room that the
    working set, the scenes renders used in the last WORKING_SET_S, leaves free: it may
    evict older scenes, never those, and never holds more than the budget."""

    WORKING_SET_S = 300.0

    def __init__(
        self, ctx: moderngl.Context, max_bytes: int, chunk_triangles: int = DEFAULT_CHUNK_TRIANGLES
    ) -> None:
        self.ctx, self.max_bytes = ctx, max_bytes
        self.chunk_triangles = chunk_triangles  # gltf_scene.upload
        # Not cachetools: eviction skips the working set and releases GL objects.
        self.items: OrderedDict[Hashable, GpuScene] = OrderedDict()
        self.rendered: dict[Hashable, float] = {}  # key -> when a render last used it
        self.hits = self.misses = 0

    @property
    def nbytes(self) -> int:
        return sum(s.nbytes for s in self.items.values())

    def keys(self) -> list[Hashable]:
        return list(self.items)

    def get(self, key: Hashable, load: Callable[[], ImportedScene]) -> tuple[GpuScene, bool]:
        """(the uploaded scene, whether it was already there)."""
        if key in self.items:
            self.items.move_to_end(key)
            self.rendered[key] = time.monotonic()
            self.hits += 1
            return self.items[key], True
        self.misses += 1
        t0 = time.perf_counter()
        imported = load()
        load_ms = (time.perf_counter() - t0) * 1e3
        gpu = upload(self.ctx, imported, self.chunk_triangles)
        gpu.upload_ms += load_ms
        self.items[key] = gpu
        self.rendered[key] = time.monotonic()
        self.trim(keep=1)
        return gpu, False

    def working_set(self) -> set[Hashable]:
        since = time.monotonic() - self.WORKING_SET_S
        return {k for k in self.items if self.rendered.get(k, -1e300) >= since}

    def warm(self, key: Hashable, load: Callable[[], ImportedScene]) -> str:
        """Import and upload a scene ahead of its first render: "hit" (already held),
        "imported", "too_big" (it alone passes the budget), "no_room" (it does not fit
        beside the working set) or "off" (no budget). Released again unless "imported"."""
        if key in self.items:
            return "hit"
        if self.max_bytes <= 0:
            return "off"
        busy = self.working_set()
        room = self.max_bytes - sum(self.items[k].nbytes for k in busy)
        if room <= 0:
            return "no_room"  # known before importing anything
        gpu = upload(self.ctx, load(), self.chunk_triangles)
        if gpu.nbytes > room:
            gpu.release()
            return "too_big" if gpu.nbytes > self.max_bytes else "no_room"
        self.items[key] = gpu
        for old in [k for k in self.items if k not in busy and k != key]:  # oldest first
            if self.nbytes <= self.max_bytes:
                break
            self.items.pop(old).release()
            self.rendered.pop(old, None)
        return "imported"

    def trim(self, keep: int = 0) -> None:
        while len(self.items) > keep and self.nbytes > self.max_bytes:
            key, old = self.items.popitem(last=False)
            self.rendered.pop(key, None)
            old.release()

    def clear(self) -> None:
        while self.items:
            self.items.popitem(last=False)[1].release()
        self.rendered.clear()
