"""A small glTF 2.0 writer for tests: numpy arrays in, GLB or self-contained glTF bytes out.

Independent of `renderer.gltf` (a test reference never imports the code it checks). The
JSON is kept in `b.doc` (a plain dict) so bad-file tests can break any field before calling
`b.glb()` / `b.gltf()`.

    b = GltfBuilder()
    img = b.add_image(rgba)                        # (H, W, 4) uint8 -> PNG in the buffer
    tex = b.add_texture(img, b.add_sampler(wrap_s=CLAMP))
    mat = b.add_material(base_color_texture=b.tex(tex, texcoord=1,
                                                   transform={"offset": [0.5, 0]}),
                         unlit=True)
    pos, uv, idx = quad_arrays(2.0, 1.0)
    mesh = b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)])
    child = b.add_node(mesh=mesh, translation=(0, 0, -3))
    b.add_node(children=[child], rotation=(0, 0.7071, 0, 0.7071), root=True)
    b.add_light("point", intensity=10.0, node=child)
    data = b.glb()
"""

from __future__ import annotations

import base64
import io
import json
import struct
from typing import Any

import numpy as np
from PIL import Image

# GL enums, as glTF stores them.
BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT, UNSIGNED_INT, FLOAT = 5120, 5121, 5122, 5123, 5125, 5126
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST = 9984, 9985
NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9986, 9987
CLAMP, MIRROR, REPEAT = 33071, 33648, 10497
POINTS, LINES, LINE_LOOP, LINE_STRIP, TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = range(7)
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963

_COMPONENT = {
    np.dtype(np.int8): BYTE,
    np.dtype(np.uint8): UNSIGNED_BYTE,
    np.dtype(np.int16): SHORT,
    np.dtype(np.uint16): UNSIGNED_SHORT,
    np.dtype(np.uint32): UNSIGNED_INT,
    np.dtype(np.float32): FLOAT,
}
_TYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 9: "MAT3", 16: "MAT4"}


def quad_arrays(
    width: float = 1.0, height: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A quad in the z = 0 plane facing +Z, centred at the origin: positions (4, 3),
    uv (4, 2) with (0, 0) at the top-left corner (glTF's UV origin), indices (6,) CCW."""
    w, h = width / 2, height / 2
    pos = np.array([[-w, -h, 0], [w, -h, 0], [w, h, 0], [-w, h, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint32)
    return pos, uv, idx


def png_bytes(rgba: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba, dtype=np.uint8)).save(out, format="PNG")
    return out.getvalue()


class GltfBuilder:
    def __init__(self) -> None:
        self.doc: dict[str, Any] = {"asset": {"version": "2.0", "generator": "cubeprobe tests"}}
        self.bin = bytearray()
        self._scene_roots: list[int] = []

    # -- low level ---------------------------------------------------------------------
    def _add(self, key: str, item: dict[str, Any]) -> int:
        self.doc.setdefault(key, []).append(item)
        return len(self.doc[key]) - 1

    def use_extension(self, name: str, required: bool = False) -> None:
        used = self.doc.setdefault("extensionsUsed", [])
        if name not in used:
            used.append(name)
        if required:
            req = self.doc.setdefault("extensionsRequired", [])
            if name not in req:
                req.append(name)

    def add_buffer_view(
        self, data: bytes, *, byte_stride: int | None = None, target: int | None = None
    ) -> int:
        while len(self.bin) % 4:
            self.bin.append(0)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if byte_stride is not None:
            view["byteStride"] = byte_stride
        if target is not None:
            view["target"] = target
        self.bin += data
        return self._add("bufferViews", view)

    def add_accessor(
        self,
        array: np.ndarray,
        *,
        type: str | None = None,
        normalized: bool = False,
        target: int | None = None,
        minmax: bool = False,
    ) -> int:
        """One accessor over its own tightly packed bufferView. `array` is (N,) or (N, k);
        its dtype picks the componentType (float32, int8/uint8, int16/uint16, uint32)."""
        arr = np.ascontiguousarray(array)
        if arr.dtype == np.float64:
            arr = arr.astype(np.float32)
        if arr.dtype == np.int64:
            arr = arr.astype(np.uint32)
        width = 1 if arr.ndim == 1 else int(np.prod(arr.shape[1:]))
        acc: dict[str, Any] = {
            "bufferView": self.add_buffer_view(arr.tobytes(), target=target),
            "componentType": _COMPONENT[arr.dtype],
            "count": int(arr.shape[0]),
            "type": type or _TYPE[width],
        }
        if normalized:
            acc["normalized"] = True
        if minmax or acc["type"] == "VEC3" and target == ARRAY_BUFFER:
            flat = arr.reshape(len(arr), -1)
            acc["min"] = [float(v) for v in flat.min(axis=0)]
            acc["max"] = [float(v) for v in flat.max(axis=0)]
        return self._add("accessors", acc)

    # -- textures ----------------------------------------------------------------------
    def add_image(self, rgba: np.ndarray | bytes, mime: str = "image/png") -> int:
        """An image in the binary buffer: an (H, W, 3|4) uint8 array (written as PNG) or
        already encoded bytes (give its `mime`)."""
        data = rgba if isinstance(rgba, bytes) else png_bytes(rgba)
        return self._add("images", {"bufferView": self.add_buffer_view(data), "mimeType": mime})

    def add_sampler(
        self,
        *,
        mag: int | None = None,
        min: int | None = None,
        wrap_s: int | None = None,
        wrap_t: int | None = None,
    ) -> int:
        s: dict[str, Any] = {}
        for key, val in (
            ("magFilter", mag),
            ("minFilter", min),
            ("wrapS", wrap_s),
            ("wrapT", wrap_t),
        ):
            if val is not None:
                s[key] = val
        return self._add("samplers", s)

    def add_texture(self, image: int, sampler: int | None = None) -> int:
        t: dict[str, Any] = {"source": image}
        if sampler is not None:
            t["sampler"] = sampler
        return self._add("textures", t)

    def tex(
        self,
        texture: int,
        *,
        texcoord: int = 0,
        transform: dict[str, Any] | None = None,
        **extra: Any,
    ) -> dict[str, Any]:
        """A textureInfo; `transform` is a KHR_texture_transform object (offset, rotation,
        scale, texCoord); `extra` adds e.g. scale= (normal) or strength= (occlusion)."""
        info: dict[str, Any] = {"index": texture, **extra}
        if texcoord:
            info["texCoord"] = texcoord
        if transform is not None:
            self.use_extension("KHR_texture_transform")
            info["extensions"] = {"KHR_texture_transform": transform}
        return info

    # -- materials, meshes, nodes, lights ---------------------------------------------------
    def add_material(
        self,
        *,
        base_color: tuple[float, ...] | None = None,
        base_color_texture: dict[str, Any] | None = None,
        metallic: float | None = None,
        roughness: float | None = None,
        metallic_roughness_texture: dict[str, Any] | None = None,
        normal_texture: dict[str, Any] | None = None,
        occlusion_texture: dict[str, Any] | None = None,
        emissive: tuple[float, float, float] | None = None,
        emissive_texture: dict[str, Any] | None = None,
        emissive_strength: float | None = None,
        alpha_mode: str | None = None,
        alpha_cutoff: float | None = None,
        double_sided: bool | None = None,
        unlit: bool = False,
        extensions: dict[str, dict[str, Any]] | None = None,
    ) -> int:
        """`extensions`: more material extensions by name (each marked used)."""
        pbr: dict[str, Any] = {}
        for key, val in (
            ("baseColorFactor", base_color),
            ("baseColorTexture", base_color_texture),
            ("metallicFactor", metallic),
            ("roughnessFactor", roughness),
            ("metallicRoughnessTexture", metallic_roughness_texture),
        ):
            if val is not None:
                pbr[key] = list(val) if isinstance(val, tuple) else val
        m: dict[str, Any] = {"pbrMetallicRoughness": pbr}
        for key, val in (
            ("normalTexture", normal_texture),
            ("occlusionTexture", occlusion_texture),
            ("emissiveFactor", list(emissive) if emissive is not None else None),
            ("emissiveTexture", emissive_texture),
            ("alphaMode", alpha_mode),
            ("alphaCutoff", alpha_cutoff),
            ("doubleSided", double_sided),
        ):
            if val is not None:
                m[key] = val
        ext: dict[str, Any] = {}
        if unlit:
            self.use_extension("KHR_materials_unlit")
            ext["KHR_materials_unlit"] = {}
        if emissive_strength is not None:
            self.use_extension("KHR_materials_emissive_strength")
            ext["KHR_materials_emissive_strength"] = {"emissiveStrength": emissive_strength}
        for name, value in (extensions or {}).items():
            self.use_extension(name)
            ext[name] = value
        if ext:
            m["extensions"] = ext
        return self._add("materials", m)

    def primitive(
        self,
        positions: np.ndarray,
        indices: np.ndarray | None = None,
        *,
        normals: np.ndarray | None = None,
        tangents: np.ndarray | None = None,
        uv0: np.ndarray | None = None,
        uv1: np.ndarray | None = None,
        colors: np.ndarray | None = None,
        colors_normalized: bool = False,
        material: int | None = None,
        mode: int | None = None,
        index_dtype: type = np.uint32,
    ) -> dict[str, Any]:
        """A primitive dict (pass a list of them to add_mesh). Arrays are written with their
        own dtype: give uint8/uint16 colours with colors_normalized=True for normalized ints."""
        attrs: dict[str, int] = {
            "POSITION": self.add_accessor(
                np.asarray(positions, np.float32), target=ARRAY_BUFFER, minmax=True
            )
        }
        for name, arr in (
            ("NORMAL", normals),
            ("TANGENT", tangents),
            ("TEXCOORD_0", uv0),
            ("TEXCOORD_1", uv1),
        ):
            if arr is not None:
                attrs[name] = self.add_accessor(np.asarray(arr, np.float32), target=ARRAY_BUFFER)
        if colors is not None:
            arr = np.asarray(colors)
            if arr.dtype == np.float64:
                arr = arr.astype(np.float32)
            attrs["COLOR_0"] = self.add_accessor(
                arr, target=ARRAY_BUFFER, normalized=colors_normalized
            )
        prim: dict[str, Any] = {"attributes": attrs}
        if indices is not None:
            prim["indices"] = self.add_accessor(
                np.asarray(indices).astype(index_dtype).ravel(), target=ELEMENT_ARRAY_BUFFER
            )
        if material is not None:
            prim["material"] = material
        if mode is not None:
            prim["mode"] = mode
        return prim

    def add_variants(self, names: list[str]) -> None:
        """KHR_materials_variants: the file's variant names (indices in this order)."""
        self.use_extension("KHR_materials_variants")
        exts = self.doc.setdefault("extensions", {})
        exts["KHR_materials_variants"] = {"variants": [{"name": n} for n in names]}

    @staticmethod
    def map_variants(prim: dict[str, Any], mappings: list[tuple[int, list[int]]]) -> None:
        """A primitive's KHR_materials_variants mappings: (material, variant indices)."""
        prim.setdefault("extensions", {})["KHR_materials_variants"] = {
            "mappings": [{"material": m, "variants": v} for m, v in mappings]
        }

    def add_mesh(self, primitives: list[dict[str, Any]], weights: list[float] | None = None) -> int:
        mesh: dict[str, Any] = {"primitives": primitives}
        if weights is not None:
            mesh["weights"] = weights
        return self._add("meshes", mesh)

    def add_node(
        self,
        *,
        mesh: int | None = None,
        children: list[int] | None = None,
        translation: tuple[float, float, float] | None = None,
        rotation: tuple[float, float, float, float] | None = None,  # quaternion x, y, z, w
        scale: tuple[float, float, float] | None = None,
        matrix: np.ndarray | None = None,  # 4x4, row-major as numpy writes it (stored column-major)
        name: str | None = None,
        root: bool = False,
    ) -> int:
        """A node; `root=True` puts it in the default scene (see `glb`)."""
        n: dict[str, Any] = {}
        if name is not None:
            n["name"] = name
        if mesh is not None:
            n["mesh"] = mesh
        if children:
            n["children"] = list(children)
        if matrix is not None:
            n["matrix"] = [float(v) for v in np.asarray(matrix, np.float64).T.ravel()]
        for key, val in (("translation", translation), ("rotation", rotation), ("scale", scale)):
            if val is not None:
                n[key] = [float(v) for v in val]
        index = self._add("nodes", n)
        if root:
            self._scene_roots.append(index)
        return index

    def add_light(
        self,
        type: str,
        *,
        node: int,
        color: tuple[float, float, float] | None = None,
        intensity: float | None = None,
        range: float | None = None,
        inner_cone_angle: float | None = None,
        outer_cone_angle: float | None = None,
    ) -> int:
        """A KHR_lights_punctual light attached to `node` (it shines along the node's -Z)."""
        self.use_extension("KHR_lights_punctual")
        light: dict[str, Any] = {"type": type}
        if color is not None:
            light["color"] = list(color)
        if intensity is not None:
            light["intensity"] = intensity
        if range is not None:
            light["range"] = range
        if type == "spot":
            spot: dict[str, Any] = {}
            if inner_cone_angle is not None:
                spot["innerConeAngle"] = inner_cone_angle
            if outer_cone_angle is not None:
                spot["outerConeAngle"] = outer_cone_angle
            light["spot"] = spot
        ext = self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {})
        lights = ext.setdefault("lights", [])
        lights.append(light)
        self.doc["nodes"][node].setdefault("extensions", {})["KHR_lights_punctual"] = {
            "light": len(lights) - 1
        }
        return len(lights) - 1

    def add_instancing(
        self,
        node: int,
        *,
        translation: np.ndarray | None = None,
        rotation: np.ndarray | None = None,  # (N, 4) x, y, z, w; int8/int16 are normalized
        scale: np.ndarray | None = None,
    ) -> None:
        """EXT_mesh_gpu_instancing on `node` (required): its mesh drawn once per row."""
        self.use_extension("EXT_mesh_gpu_instancing", required=True)
        attrs: dict[str, int] = {}
        for name, arr in (("TRANSLATION", translation), ("ROTATION", rotation), ("SCALE", scale)):
            if arr is not None:
                a = np.asarray(arr)
                a = a if a.dtype in (np.int8, np.int16) else a.astype(np.float32)
                attrs[name] = self.add_accessor(a, normalized=a.dtype != np.float32)
        ext = self.doc["nodes"][node].setdefault("extensions", {})
        ext["EXT_mesh_gpu_instancing"] = {"attributes": attrs}

    def add_scene(self, nodes: list[int]) -> int:
        return self._add("scenes", {"nodes": list(nodes)})

    # -- output ------------------------------------------------------------------------
    def _finish(self) -> dict[str, Any]:
        doc = json.loads(json.dumps(self.doc))  # a copy: output never mutates the builder
        if "scenes" not in doc:
            roots = self._scene_roots or [
                i for i in range(len(doc.get("nodes", []))) if not _is_child(doc, i)
            ]
            doc["scenes"] = [{"nodes": roots}]
            doc["scene"] = 0
        return doc

    def glb(self) -> bytes:
        doc = self._finish()
        body = bytes(self.bin)
        if body:
            doc["buffers"] = [{"byteLength": len(body)}]
        js = json.dumps(doc, separators=(",", ":")).encode()
        js += b" " * (-len(js) % 4)
        body += b"\0" * (-len(body) % 4)
        chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
        if body:
            chunks += struct.pack("<II", len(body), 0x004E4942) + body
        return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks

    def gltf(self) -> bytes:
        """The same scene as glTF JSON, the buffer (images included) as one data: URI."""
        doc = self._finish()
        if self.bin:
            uri = "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
            doc["buffers"] = [{"byteLength": len(self.bin), "uri": uri}]
        return json.dumps(doc).encode()


def _is_child(doc: dict[str, Any], index: int) -> bool:
    return any(index in n.get("children", []) for n in doc.get("nodes", []))


def glb_from_json(doc: dict[str, Any] | bytes, body: bytes = b"") -> bytes:
    """A GLB from a raw JSON dict (or JSON text) and binary chunk (for bad-file tests)."""
    js = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body += b"\0" * (-len(body) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
    if body:
        chunks += struct.pack("<II", len(body), 0x004E4942) + body
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def draco_grid_glb() -> bytes:
    """An 8 x 8 vertex grid (98 triangles) with UVs as a KHR_draco_mesh_compression GLB;
    accessors 0 POSITION, 1 TEXCOORD_0, 2 indices."""
    import DracoPy

    ys, xs = np.mgrid[0:8, 0:8]
    pos = np.stack([xs.ravel(), ys.ravel(), np.zeros(64)], axis=1).astype(np.float64)
    q = (ys[:-1, :-1] * 8 + xs[:-1, :-1]).ravel()
    faces = np.stack([np.stack([q, q + 1, q + 9], 1), np.stack([q, q + 9, q + 8], 1)], 1)
    encoded = DracoPy.encode(pos, faces.reshape(-1, 3).astype(np.uint32), tex_coord=pos[:, :2])
    ids = {a["attribute_type"]: a["unique_id"] for a in DracoPy.decode(encoded).attributes}
    b = GltfBuilder()
    b.use_extension("KHR_draco_mesh_compression", required=True)
    view = b.add_buffer_view(encoded)
    b.doc["accessors"] = [
        {"componentType": 5126, "count": 64, "type": "VEC3"},
        {"componentType": 5126, "count": 64, "type": "VEC2"},
        {"componentType": 5125, "count": len(faces.ravel()), "type": "SCALAR"},
    ]
    ext = {"bufferView": view, "attributes": {"POSITION": ids[0], "TEXCOORD_0": ids[3]}}
    prim = {
        "attributes": {"POSITION": 0, "TEXCOORD_0": 1},
        "indices": 2,
        "extensions": {"KHR_draco_mesh_compression": ext},
    }
    b.add_node(mesh=b.add_mesh([prim]))
    return b.glb()


def costly_files() -> dict[str, bytes]:
    """Issue 23's files (as small as the attack run's): 150,000 primitives of a quad, a
    100,000-deep node chain with a mesh on every node."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv)]))
    doc, body = b._finish(), bytes(b.bin)
    doc["buffers"] = [{"byteLength": len(body)}]
    many = json.loads(json.dumps(doc))
    many["meshes"][0]["primitives"] *= 150_000
    chain = json.loads(json.dumps(doc))
    chain["nodes"] = [{"mesh": 0, "children": [i + 1]} for i in range(99_999)] + [{"mesh": 0}]
    chain["scenes"] = [{"nodes": [0]}]
    return {"many": glb_from_json(many, body), "chain": glb_from_json(chain, body)}
