"""The real sample assets (../shared/gltf) render, and the four test models show what their
SOURCE-README.md says at the places it says: the test projects those world positions into
probe texels itself (raycast.project, from the README's face table) and reads the colours.

Scenes are lit by ambient light only (1, 1, 1): a lit texel then shows its base colour."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.scenefile import load_scene_file
from tests.gltf import raycast as rc
from tests.gltf.render_probe import MemoryScenes, render
from tests.gltf.samples import sample_file as _file
from tests.gltf.samples import samples_dir
from tests.readers import levels_from_output

# Flat white ambient alone: no sky light and no bounce, so a texel reads its texture's colour.
AMBIENT = {
    "background": {"type": "color", "color": [0, 0, 0]},
    "ambient": [1, 1, 1],
    "sky_light": 0.0,
    "bounces": 0,
}


def _doc(name: str) -> dict[str, Any]:
    """The file's JSON, read here (not by the importer) for node and accessor data."""
    data = _file(name).read_bytes()
    if data[:4] == b"glTF":
        (length,) = struct.unpack("<I", data[12:16])
        return json.loads(data[20 : 20 + length])
    return json.loads(data)


def _faces(
    name: str, eye: tuple[float, float, float], n: int, file_lights: bool = True, **scene: Any
) -> np.ndarray:
    scenes = MemoryScenes()
    ref = {"id": scenes.add(load_scene_file(_file(name)).data), "lights": file_lights}
    body = {
        "size": n,
        "position": list(eye),
        "layout": "faces",
        "scene": {**AMBIENT, "gltf": ref, **scene},
    }
    return levels_from_output("png", "faces", render(body, scenes).data)[0][..., :3].astype(int)


def _outside(name: str) -> tuple[float, float, float]:
    """A probe position in front of the model (+Z of its bounds), looking at it along -Z."""
    from renderer.gltf import import_gltf

    scene = import_gltf(load_scene_file(_file(name)).data)
    lo, hi = np.array(scene.bounds_min), np.array(scene.bounds_max)
    centre, extent = (lo + hi) / 2, float(np.max(hi - lo))
    return float(centre[0]), float(centre[1]), float(hi[2] + 1.2 * extent)


def _at(faces: np.ndarray, eye: tuple[float, float, float], point: Any) -> np.ndarray:
    f, r, c = rc.project(eye, tuple(float(v) for v in point), faces.shape[1])
    return faces[f, r, c]


def _srgb(linear: Any) -> np.ndarray:
    return rc.linear_to_srgb8(np.asarray(linear, dtype=np.float64))


RENDERABLE = [
    "AlphaBlendModeTest",
    "BoxMeshopt",
    "BoxVertexColors",
    "DamagedHelmet",
    "Duck-Draco",
    "Fox",
    "LightsPunctualLamp",
    "MultiUVTest",
    "NormalTangentTest",
    "OrientationTest",
    "StainedGlassLamp-KTX-BasisU",  # KTX2 textures only (KHR_texture_basisu): see below too
    "TextureCoordinateTest",
    "TextureSettingsTest",
    "TextureTransformTest",
]


def test_every_sample_is_rendered() -> None:
    """A sample added to ../shared/gltf is listed here, so none goes untested."""
    folders = sorted(p.name for p in samples_dir().iterdir() if p.is_dir())
    assert folders == sorted(RENDERABLE)


@pytest.mark.slow
@pytest.mark.parametrize("name", RENDERABLE)
def test_every_sample_renders_something(name: str) -> None:
    """Seen from outside its bounds, along -Z, each model covers part of the -Z face."""
    eye = _outside(name)  # a refusal (GltfError) is a failure: every one here must import
    lights = [{"type": "directional", "direction": [0.3, -0.5, -1.0], "intensity": 2.0}]
    faces = _faces(name, eye, 48, lights=lights, ambient=[0.3, 0.3, 0.3])
    covered = (faces[5].max(axis=-1) > 0).mean()
    assert covered > 0.005, f"{name} covers {covered:.1%} of the -Z face"


def _outside_depth(name: str) -> float:
    from renderer.gltf import import_gltf

    return float(import_gltf(load_scene_file(_file(name)).data).bounds_max[2])


def _untextured(data: bytes) -> bytes:
    """The same glTF (self-contained JSON) with every texture reference of its materials
    dropped: what the lamp would look like if its KTX2 images were not used."""
    doc = json.loads(data)
    for m in doc["materials"]:
        for holder in (m, m.get("pbrMetallicRoughness", {})):
            for key in [k for k in holder if k.endswith("Texture")]:
                del holder[key]
    return json.dumps(doc).encode()


def test_basisu_only_lamp_renders_its_ktx2_textures() -> None:
    """StainedGlassLamp-KTX-BasisU (KTX2 images only) renders, and its texels show the
    textures: many more distinct colours than, and unlike, the same lamp without them."""
    name = "StainedGlassLamp-KTX-BasisU"
    x, y, z = _outside(name)
    eye = (x, y, z - 0.5 * (z - _outside_depth(name)))  # halfway in: the lamp is slender
    data = load_scene_file(_file(name)).data
    faces = {}
    for label, scene_data in (("ktx2", data), ("plain", _untextured(data))):
        scenes = MemoryScenes()
        body = {
            "size": 48,
            "position": list(eye),
            "layout": "faces",
            "scene": {**AMBIENT, "gltf": {"id": scenes.add(scene_data), "lights": False}},
        }
        out = levels_from_output("png", "faces", render(body, scenes).data)[0][..., :3]
        faces[label] = out[5].astype(int)  # -Z: the face looking at the lamp
    covered = faces["ktx2"].max(axis=-1) > 0
    assert covered.mean() > 0.05, f"the lamp covers {covered.mean():.1%} of the -Z face"
    distinct = {k: len(np.unique(v[covered] // 8, axis=0)) for k, v in faces.items()}
    assert distinct["ktx2"] > 40 and distinct["ktx2"] > 2 * distinct["plain"], distinct
    differ = np.abs(faces["ktx2"] - faces["plain"]).max(axis=-1)[covered] > 24
    assert differ.mean() > 0.3, f"only {differ.mean():.1%} of the lamp's texels differ"


def test_lights_punctual_lamp_is_lit_by_its_own_lights() -> None:
    eye = _outside("LightsPunctualLamp")
    on = _faces("LightsPunctualLamp", eye, 48, ambient=[0, 0, 0])
    off = _faces("LightsPunctualLamp", eye, 48, file_lights=False, ambient=[0, 0, 0])
    assert on[5].sum() > 2 * off[5].sum() + 1000


def _world(doc: dict[str, Any], node: int, parent: np.ndarray | None = None) -> np.ndarray:
    n = doc["nodes"][node]
    if "matrix" in n:
        local = np.asarray(n["matrix"], dtype=np.float64).reshape(4, 4).T
    else:
        local = rc.trs(
            tuple(n.get("translation", (0, 0, 0))),
            tuple(n.get("rotation", (0, 0, 0, 1))),
            tuple(n.get("scale", (1, 1, 1))),
        )
    return (np.eye(4) if parent is None else parent) @ local


def _node_index(doc: dict[str, Any], name: str) -> int:
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def _mesh_bounds(doc: dict[str, Any], mesh: int) -> tuple[np.ndarray, np.ndarray]:
    acc = [doc["accessors"][p["attributes"]["POSITION"]] for p in doc["meshes"][mesh]["primitives"]]
    lo = np.min([a["min"] for a in acc], axis=0)
    hi = np.max([a["max"] for a in acc], axis=0)
    return lo, hi


def test_orientation_test_arrows_point_at_their_targets() -> None:
    """From the centre of the base cube (its faces culled from inside) every arrow is seen
    from below; 70% of the way from an arrow's base to its target (baked in world space)
    must show the arrow's own colour. A transposed rotation turns the arrow away."""
    doc = _doc("OrientationTest")
    eye = (0.0, 0.0, 0.0)
    faces = _faces("OrientationTest", eye, 256)
    for axis in ("X1", "X2", "Y1", "Y2", "Z1", "Z2"):
        arrow = doc["nodes"][_node_index(doc, f"Arrow{axis}")]
        target = doc["nodes"][_node_index(doc, f"Target{axis}")]
        base = _world(doc, _node_index(doc, f"Arrow{axis}"))[:3, 3]
        lo, hi = _mesh_bounds(doc, target["mesh"])  # vertices already in world space
        point = base + 0.7 * ((lo + hi) / 2 - base)
        material = doc["meshes"][arrow["mesh"]]["primitives"][0]["material"]
        colour = doc["materials"][material]["pbrMetallicRoughness"]["baseColorFactor"][:3]
        got = _at(faces, eye, point)
        assert np.abs(got - _srgb(colour)).max() <= 2, f"arrow {axis}: {got} at {point}"


def test_texture_transform_test_arrows_point_at_their_green_markers() -> None:
    """The tip of each arrow (the black texels nearest a marker) ends next to the green
    ("Correct") marker, and farther from the yellow ("Not supported") and red ("Error")
    ones. The offset row shows the quadrant of UV.png the offset selects, not yellow."""
    doc = _doc("TextureTransformTest")
    eye, n = (0.0, 0.0, 2.5), 512
    grey = {"type": "color", "color": [0.5, 0.5, 0.5]}  # markers stick out of their quads
    faces = _faces("TextureTransformTest", eye, n, background=grey)
    # Where each -Z texel's ray meets the quads' plane z = 0.
    dirs = rc.texel_directions(n, "fov")[5]
    hit = (np.asarray(eye) + dirs * (-eye[2] / dirs[..., 2:3]))[..., :2]
    dark = hit[faces[5].max(axis=-1) < 80]
    for group in ("Rotation", "Scale", "All"):
        parent = _world(doc, _node_index(doc, group))
        near = dark[np.abs(dark - parent[:2, 3]).max(axis=1) < 0.5]  # this quad's arrow
        assert len(near) > 200, group
        gaps = {}
        for marker in ("Correct", "Not Supported", "Error"):
            name = f"{group} - {marker}"
            if any(node.get("name") == name for node in doc["nodes"]):
                m = _world(doc, _node_index(doc, name), parent)
                assert _at(faces, eye, m[:3, 3]).max() > 150, f"{name}: marker not seen"
                # Distance from the marker's square to the nearest black texel.
                gaps[marker] = float(np.abs(near - m[:2, 3]).max(axis=1).min() - 0.5 * m[0, 0])
        assert gaps["Correct"] < 0.06, (group, gaps)
        assert all(gaps["Correct"] + 0.05 < g for k, g in gaps.items() if k != "Correct"), gaps
    uv = np.asarray(Image.open(_file("TextureTransformTest").parent / "UV.png").convert("RGB"))

    def dominant(part: np.ndarray) -> np.ndarray:
        colours, counts = np.unique(part.reshape(-1, 3), axis=0, return_counts=True)
        return colours[np.argmax(counts)].astype(int)

    yellow_tl = dominant(uv[:128, :128])
    quadrant = {
        "Offset U": dominant(uv[:128, 128:]),
        "Offset V": dominant(uv[128:, :128]),
        "Offset UV": dominant(uv[128:, 128:]),
    }
    for name, want in quadrant.items():
        centre = _world(doc, _node_index(doc, name))[:3, 3]
        samples = [
            _at(faces, eye, centre + np.array([dx, dy, 0.0]))
            for dx in np.linspace(-0.4, 0.4, 9)
            for dy in np.linspace(-0.4, 0.4, 9)
        ]
        close = sum(int(np.abs(s - want).max() <= 12) for s in samples)
        yellow = sum(int(np.abs(s - yellow_tl).max() <= 12) for s in samples)
        assert close > 0.4 * len(samples) and yellow == 0, (name, close, yellow)


def test_texture_coordinate_test_shows_each_corner_of_the_template_in_its_corner() -> None:
    """README: TopLeft_TEXCOORD_0 runs over 0..0.4 of the template's upper-left part, so
    each square shows its corner of the template (v = 0 at the image's top) tinted by its
    factor. Where the template has dark text, the render must be dark, and light elsewhere."""
    doc = _doc("TextureCoordinateTest")
    template = Image.open(_file("TextureCoordinateTest").parent / "TextureCoordinateTemplate.png")
    lum = rc.srgb_to_linear(np.asarray(template.convert("L"), dtype=np.float64))
    n = 384
    dirs = rc.texel_directions(n, "fov")[5]  # the -Z face
    for prefix in ("TopLeft", "TopRight", "BottomLeft", "BottomRight"):
        mesh = next(i for i, m in enumerate(doc["meshes"]) if m["name"] == f"{prefix}Mesh")
        prim = doc["meshes"][mesh]["primitives"][0]
        lo, hi = _mesh_bounds(doc, mesh)
        tex = doc["accessors"][prim["attributes"]["TEXCOORD_0"]]
        factor = np.array(
            doc["materials"][prim["material"]]["pbrMetallicRoughness"]["baseColorFactor"][:3]
        )
        centre = (lo + hi) / 2
        eye = (float(centre[0]), float(centre[1]), 0.6)
        faces = _faces("TextureCoordinateTest", eye, n)
        # Where each -Z texel's ray meets the square's plane (z = 0), and its uv there.
        hit = np.asarray(eye) + dirs * (-eye[2] / dirs[..., 2:3])
        fx = (hit[..., 0] - lo[0]) / (hi[0] - lo[0])
        fy = (hi[1] - hit[..., 1]) / (hi[1] - lo[1])  # from the square's top edge down
        inside = (fx > 0.03) & (fx < 0.97) & (fy > 0.03) & (fy < 0.97)
        u = tex["min"][0] + fx * (tex["max"][0] - tex["min"][0])
        v = tex["min"][1] + fy * (tex["max"][1] - tex["min"][1])
        h, w = lum.shape
        expected = lum[
            np.clip((v * h).astype(int), 0, h - 1), np.clip((u * w).astype(int), 0, w - 1)
        ]
        c = int(np.argmax(factor))
        got = rc.srgb_to_linear(faces[5][..., c]) / factor[c]
        text = inside & (expected < 0.2)
        paper = inside & (expected > 0.9)
        assert text.sum() > 150 and paper.sum() > 10000, prefix
        assert (got[text] < 0.5).mean() > 0.75, f"{prefix}: the template's text is not there"
        assert (got[paper] > 0.7).mean() > 0.97, f"{prefix}: dark where the template is white"


def test_texture_settings_test_shows_green_and_no_red_in_every_test_box() -> None:
    """README: every box of the "Test" column should look like its "Sample pass" box:
    green checkmarks (solid green for the clamp tests); each failure (wrong wrap mode,
    doubleSided ignored) shows a red shape instead."""
    doc = _doc("TextureSettingsTest")
    eye = (1.5, -1.0, 9.0)
    faces = _faces("TextureSettingsTest", eye, 512)
    root = _world(doc, 0)
    tests = [
        "TextureMirrorMeshT", "TextureMirrorMeshS", "TextureRepeatMeshT", "TextureRepeatMeshS",
        "TextureClampMeshT", "TextureClampMeshS", "DoubleSidedMesh", "SingleSidedMesh",
    ]  # fmt: skip
    for name in tests:
        mesh = next(i for i, m in enumerate(doc["meshes"]) if m["name"] == name)
        lo, hi = _mesh_bounds(doc, mesh)
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])]) @ root.T  # fmt: skip
        wlo, whi = corners[:, :3].min(axis=0), corners[:, :3].max(axis=0)
        pixels = np.array([
            _at(faces, eye, (x, y, whi[2]))
            for x in np.linspace(wlo[0], whi[0], 60)
            for y in np.linspace(wlo[1], whi[1], 20)
        ])  # fmt: skip
        red = (pixels[:, 0] > 150) & (pixels[:, 1] < 90) & (pixels[:, 2] < 90)
        green = (pixels[:, 1] > 150) & (pixels[:, 0] < 90) & (pixels[:, 2] < 90)
        assert not red.any(), f"{name}: {red.sum()} red texels (a failed test)"
        assert green.sum() > 20, f"{name}: no green checkmark"


def test_box_vertex_colors_interpolates_its_colours() -> None:
    eye = _outside("BoxVertexColors")
    face = _faces("BoxVertexColors", eye, 64)[5]
    covered = face[face.max(axis=-1) > 0]
    assert len(np.unique(covered // 16, axis=0)) > 10  # a gradient, not one colour


def test_damaged_helmet_glows_without_any_light() -> None:
    """Its emissive texture shows with no light and no ambient; the rest stays black."""
    eye = _outside("DamagedHelmet")
    face = _faces("DamagedHelmet", eye, 64, ambient=[0, 0, 0])[5]
    glowing = (face.max(axis=-1) > 40).mean()
    assert 0.001 < glowing < 0.2
