"""`import_gltf` and `inspect_gltf`: the file in, one scene (or the whole file's summary) out."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from ..limits import RenderLimits, default_limits
from . import extensions, images, instancing, lights, variants
from .accessors import Accessors
from .bake import bake, column_bounds, prepare
from .container import Container, open_container
from .images import check_total_texels
from .jsonpath import Obj, array, as_index, numbers, obj
from .materials import Materials
from .model import DrawItem, GltfError, ImportedScene, LightData, MaterialData, SceneInfo
from .nodes import Placed, place, reached, scene_index
from .primitives import TRIANGLES, Geometry, load, mode_of, triangle_count

T = TypeVar("T")
MAX_WARNINGS = 50  # a file with thousands of line primitives must not answer thousands of lines


def _capped(warnings: list[str]) -> list[str]:
    if len(warnings) <= MAX_WARNINGS:
        return list(warnings)
    return [*warnings[:MAX_WARNINGS], f"... and {len(warnings) - MAX_WARNINGS} more warnings"]


class Reader:
    """One file, opened and checked once; scenes are built from shared, cached reads."""

    def __init__(
        self, container: Container, limits: RenderLimits, variant: str | None = None
    ) -> None:
        self.c = container
        self.doc = container.doc
        self.limits = limits
        self.warnings = container.warnings
        self.warnings.extend(extensions.check(self.doc))
        self.acc = Accessors(container, max_elements=3 * limits.max_triangles + 3)
        # Decoding is what costs memory: the sum of the headers is checked before any.
        check_total_texels(
            self.acc,
            len(array(self.doc, "images", "")),
            limits.max_total_texture_pixels,
            limits.max_texture_pixels,
        )
        self.materials = Materials(
            self.acc, limits.max_texture_pixels, limits.max_total_texture_pixels, self.warnings
        )
        self.n_materials = len(array(self.doc, "materials", ""))
        self.n_meshes = len(array(self.doc, "meshes", ""))
        n_nodes = len(array(self.doc, "nodes", ""))
        if n_nodes > limits.max_nodes:  # before the hierarchy is walked
            raise GltfError("nodes", f"{n_nodes} nodes: more than {limits.max_nodes} (MAX_NODES)")
        self.n_variants = len(variants.variant_names(self.doc))
        self.variant = None if variant is None else variants.variant_index(self.doc, variant)
        self._geometry: dict[tuple[int, int, tuple[float, ...], int | None], Geometry] = {}
        self._prefetched = False
        self.every_image = False  # inspect_gltf decodes every image, used or not

    def warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)

    def _mesh(self, node: Obj, n: int) -> tuple[int, Obj] | None:
        if "mesh" not in node:
            return None
        m = as_index(node["mesh"], self.n_meshes, f"nodes[{n}].mesh", "meshes")
        return m, obj(self.doc["meshes"][m], f"meshes[{m}]")

    def count(self, order: list[int], s: int) -> int:
        """Triangles the scene draws, from accessor counts only, checked against the limit;
        and its draw items (each costs the importer and the renderer, however small)."""
        total = 0
        items = 0
        for n in order:
            node = obj(self.doc["nodes"][n], f"nodes[{n}]")
            found = self._mesh(node, n)
            if found is None:
                continue
            m, mesh = found
            prims = array(mesh, "primitives", f"meshes[{m}]")
            if not prims:
                raise GltfError(f"meshes[{m}].primitives", "must not be empty")
            copies = instancing.instance_count(self.acc, node, n)
            items += copies * len(prims)
            if items > self.limits.max_draw_items:
                raise GltfError(
                    f"scenes[{s}]",
                    f"more than {self.limits.max_draw_items} draw items, primitives times "
                    f"the instances of their mesh (MAX_DRAW_ITEMS), at nodes[{n}]",
                )
            for k, prim in enumerate(prims):
                where = f"meshes[{m}].primitives[{k}]"
                total += copies * triangle_count(self.acc, obj(prim, where), where)
            if total > self.limits.max_triangles:
                raise GltfError(
                    f"scenes[{s}]",
                    f"more than {self.limits.max_triangles} triangles (MAX_TRIANGLES)",
                )
        return total

    def scene(self, scene: int | None) -> ImportedScene:
        s = scene_index(self.doc, scene)
        order, parent = reached(self.doc, s)
        self.count(order, s)  # what it costs, before any matrix or vertex is made
        if not self._prefetched:  # once the limits passed: the images, decoded in threads
            self._prefetched = True
            n = len(array(self.doc, "images", ""))
            indices = list(range(n)) if self.every_image else _texture_images(self.doc, n)
            lim = self.limits
            images.prefetch(self.acc, indices, lim.max_texture_pixels, self.materials.budget)
        placed = place(self.doc, order, parent)
        items: list[DrawItem] = []
        found_lights: list[LightData] = []
        used: set[int] = set()
        for p in placed:
            node = obj(self.doc["nodes"][p.node], f"nodes[{p.node}]")
            light = lights.node_light(self.doc, node, p.node, p.world)
            if light is not None:
                found_lights.append(light)
            if "camera" in node:
                self.warn("cameras are ignored: probes are placed by the request")
            found = self._mesh(node, p.node)
            if found is not None:
                items.extend(self._instance(p, node, *found, used))
        if len(found_lights) > self.limits.max_lights:
            raise GltfError(f"scenes[{s}]", f"more than {self.limits.max_lights} lights")
        mats = [
            self.materials.material(i) if i in used else MaterialData()  # never drawn
            for i in range(self.n_materials)
        ]
        mats.append(MaterialData())  # the default material, for primitives without one
        lo, hi = _bounds(items)
        return ImportedScene(
            items=items,
            materials=mats,
            images=list(self.materials.images),
            lights=found_lights,
            bounds_min=lo,
            bounds_max=hi,
            warnings=_capped(self.warnings),
        )

    def _instance(self, p: Placed, node: Obj, m: int, mesh: Obj, used: set[int]) -> list[DrawItem]:
        where_node = f"nodes[{p.node}]"
        world = p.world
        if "skin" in node:
            # Bind pose: every joint matrix is the identity, so the vertices are taken as
            # they are, and the spec has the skinned mesh's own node transform ignored.
            as_index(node["skin"], len(array(self.doc, "skins", "")), f"{where_node}.skin", "skins")
            world = np.eye(4)
            self.warn("skins are drawn in the bind pose (no animation)")
        prims = array(mesh, "primitives", f"meshes[{m}]")
        weights = self._weights(node, mesh, m, p.node, prims)
        local = instancing.instance_matrices(self.acc, node, p.node)
        worlds = [world] if local is None else list(world @ local)
        out = []
        for k, raw in enumerate(prims):
            where = f"meshes[{m}].primitives[{k}]"
            prim = obj(raw, where)
            if mode_of(prim, where) < TRIANGLES:
                self.warn(f"{where}: points and lines are skipped")
                continue
            found_mat = self._material_of(prim, where)
            if found_mat is not None:
                mat = found_mat
                used.add(mat)
                material = self.materials.material(mat)
            else:
                mat, material = self.n_materials, MaterialData()
            tangent_uv = None
            mapped = material.normal_texture or material.layers.clearcoat_normal_texture
            if mapped is not None:
                tangent_uv = mapped.texcoord
            key = (m, k, weights, tangent_uv)
            if key not in self._geometry:
                raw_key = (m, k, weights, None)
                if raw_key not in self._geometry:
                    self._geometry[raw_key] = prepare(
                        load(self.acc, prim, where, list(weights)), None
                    )
                self._geometry[key] = prepare(self._geometry[raw_key], tangent_uv)
            for w in worlds:
                item = bake(self._geometry[key], w, mat, p.node)
                if item is not None and item.triangle_count:
                    out.append(item)
        return out

    def _material_of(self, prim: Obj, where: str) -> int | None:
        """The primitive's material: the variant's mapping when it has one, else its own
        (None: the default material)."""
        if self.variant is not None:
            mapped = variants.mapped_material(
                prim, where, self.variant, self.n_variants, self.n_materials
            )
            if mapped is not None:
                return mapped
        if "material" not in prim:
            return None
        return as_index(prim["material"], self.n_materials, f"{where}.material", "materials")

    def _weights(
        self, node: Obj, mesh: Obj, m: int, n: int, prims: list[object]
    ) -> tuple[float, ...]:
        n_targets = max(
            (
                len(t)
                for p in prims
                if isinstance(p, dict) and isinstance(t := p.get("targets"), list)
            ),
            default=0,
        )
        if n_targets == 0:
            return ()
        default = (0.0,) * n_targets
        if "weights" in node:
            w = numbers(node, "weights", f"nodes[{n}]", default)
        else:
            w = numbers(mesh, "weights", f"meshes[{m}]", default)
        self.warn("morph targets are drawn with their default weights (no animation)")
        return w


def _texture_images(doc: Obj, n: int) -> list[int]:
    """The images textures name (`source`, EXT_texture_webp's): those materials can use.
    Anything malformed is left to the readers, which report it."""
    found: set[int] = set()
    textures = doc.get("textures")
    for tex in textures if isinstance(textures, list) else []:
        if not isinstance(tex, dict):
            continue
        ext = tex.get("extensions")
        webp = ext.get("EXT_texture_webp") if isinstance(ext, dict) else None
        for src in (tex.get("source"), webp.get("source") if isinstance(webp, dict) else None):
            if type(src) is int and 0 <= src < n:
                found.add(src)
    return sorted(found)


def _bounds(items: list[DrawItem]) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    if not items:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    boxes = [column_bounds(it.positions) for it in items]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    return (float(lo[0]), float(lo[1]), float(lo[2])), (float(hi[0]), float(hi[1]), float(hi[2]))


def _guarded(work: Callable[[], T]) -> T:
    """Only GltfError leaves the importer, whatever the input: anything else a check missed
    (a numpy or decoder error on a hostile file) is wrapped, never passed on."""
    try:
        return work()
    except GltfError:
        raise
    except Exception as exc:  # the contract: nothing but GltfError leaves, whatever the file
        raise GltfError("file", f"cannot be read ({type(exc).__name__}: {exc})") from None


def import_gltf(
    data: bytes,
    *,
    scene: int | None = None,
    limits: RenderLimits | None = None,
    resolve: Callable[[str], bytes] | None = None,
    variant: str | None = None,
) -> ImportedScene:
    """One scene of a GLB or glTF file (its `scene`, else 0) ready to draw, with the
    materials of the KHR_materials_variants `variant` (None: the primitives' own)."""
    lim = limits or default_limits()
    return _guarded(lambda: Reader(open_container(bytes(data), resolve), lim, variant).scene(scene))


def inspect_gltf(data: bytes, *, limits: RenderLimits | None = None) -> SceneInfo:
    """Validates the whole file (every scene, every image) and summarises it."""
    lim = limits or default_limits()
    return _guarded(lambda: _inspect(bytes(data), lim))


def _inspect(data: bytes, limits: RenderLimits) -> SceneInfo:
    reader = Reader(open_container(data), limits)
    doc = reader.doc
    reader.every_image = True
    n_scenes = len(array(doc, "scenes", ""))
    default = scene_index(doc, None)
    main = reader.scene(default)
    per_scene = [
        main.triangle_count if s == default else reader.scene(s).triangle_count
        for s in range(n_scenes)
    ]
    for i in range(reader.n_materials):
        reader.materials.material(i)
    variants.check_mappings(doc, reader.n_materials)
    for i in range(len(array(doc, "images", ""))):
        reader.materials.check_image(i)
    return SceneInfo(
        triangles=main.triangle_count,
        nodes=len(array(doc, "nodes", "")),
        meshes=reader.n_meshes,
        materials=reader.n_materials,
        textures=len(array(doc, "textures", "")),
        lights=len(lights.file_lights(doc)),
        bounds_min=main.bounds_min,
        bounds_max=main.bounds_max,
        extensions_used=[str(e) for e in array(doc, "extensionsUsed", "")],
        warnings=_capped(reader.warnings),
        scenes=n_scenes,
        default_scene=default,
        scene_triangles=per_scene,
        variants=variants.variant_names(doc),
    )
