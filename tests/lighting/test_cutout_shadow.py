"""Issue 10, shadows of glTF alpha cutouts: a square with a checkerboard alpha texture, as a
MASK material and as a BLEND one, hangs between a sun and a ground plane. Ground texels
whose ray to the sun crosses an opaque cell read the unlit value, those under a hole (or
beside the square) the lit value of the same probe without shadows, but within 2 texels
of a cell's edge. MASK casts where alpha >= its alphaCutoff, BLEND as if MASK at 0.5."""

from __future__ import annotations

import numpy as np
import pytest

from tests.gltf.builder import NEAREST, GltfBuilder
from tests.gltf.render_probe import MemoryScenes
from tests.lighting.geometry import hit_plane_y, srgb8, stable_classes, texel_directions
from tests.lighting.probe import rgb

EYE = np.array([0.3, 0.8, -0.2])
TRAVEL = np.array([0.15, -1.0, 0.1]) / np.linalg.norm([0.15, -1.0, 0.1])
QUAD_Y, CELLS = 1.5, 4  # the square: |x|, |z| < 1 at y = QUAD_Y, CELLS x CELLS texels
HALF = 10.0
AMBIENT, ALBEDO = 0.05, 0.8
# (alphaMode, alphaCutoff, alpha of the opaque cells, alpha of the holes)
MODES = {"MASK": ("MASK", 0.3, 0.4, 0.1), "BLEND": ("BLEND", None, 0.8, 0.2)}


def square_glb(mode: str) -> bytes:
    alpha_mode, cutoff, solid, hole = MODES[mode]
    r, c = np.mgrid[0:CELLS, 0:CELLS]
    rgba = np.full((CELLS, CELLS, 4), 200, np.uint8)
    rgba[..., 3] = np.where((r + c) % 2 == 0, round(solid * 255), round(hole * 255))
    b = GltfBuilder()
    tex = b.add_texture(b.add_image(rgba), b.add_sampler(mag=NEAREST, min=NEAREST))
    mat = b.add_material(
        base_color_texture=b.tex(tex),
        alpha_mode=alpha_mode,
        alpha_cutoff=cutoff,
        double_sided=True,
    )
    pos = np.array([[-1, QUAD_Y, -1], [1, QUAD_Y, -1], [1, QUAD_Y, 1], [-1, QUAD_Y, 1]], float)
    uv = (pos[:, [0, 2]] + 1.0) / 2.0  # u along x, v along z (v = 0: the image's top row)
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    idx = np.array([0, 2, 1, 0, 3, 2], np.uint32)  # counter-clockwise seen from above
    mesh = b.add_mesh([b.primitive(pos, idx, normals=normals, uv0=uv, material=mat)])
    b.add_node(mesh=mesh, root=True)
    return b.glb()


def request(scene_id: str, shadows: bool) -> dict:
    return {
        "size": 64,
        "layout": "faces",
        "position": EYE.tolist(),
        "scene": {
            "background": {"type": "color", "color": [0, 0, 0]},
            "ambient": [AMBIENT] * 3,
            "bounces": 0,  # direct light alone: no light bounced off the ground and square
            "lights": [
                {
                    "type": "directional",
                    "direction": TRAVEL.tolist(),
                    "intensity": 2.0,
                    "shadows": shadows,
                }
            ],
            "objects": [
                {
                    "type": "plane",
                    "size": [2 * HALF, 2 * HALF],
                    "material": {"color": [ALBEDO] * 3, "roughness": 1.0},
                }
            ],
            "gltf": {"id": scene_id, "lights": False},
        },
    }


def classify(n: int, offset: tuple[float, float]) -> np.ndarray:
    """0 not the ground, 1 ground beside the square, 2 under an opaque cell, 3 under a hole."""
    d = texel_directions(n, offset)
    t, p = hit_plane_y(EYE, d, 0.0, HALF)
    on_ground = np.isfinite(t)  # the eye is under the square: downward rays see ground
    q = p - TRAVEL * (QUAD_Y / -TRAVEL[1])  # where the ray to the sun crosses the square
    inside = (np.abs(q[..., 0]) < 1.0) & (np.abs(q[..., 2]) < 1.0)
    col = np.floor((q[..., 0] + 1.0) / 2.0 * CELLS)
    row = np.floor((q[..., 2] + 1.0) / 2.0 * CELLS)
    cell = np.where((row + col) % 2 == 0, 2, 3)
    return np.where(on_ground, np.where(inside, cell, 1), 0)


@pytest.mark.parametrize("mode", sorted(MODES))
def test_the_ground_under_a_cutout_has_its_holes(mode: str) -> None:
    scenes = MemoryScenes()
    scene_id = scenes.add(square_glb(mode))
    lit = rgb(request(scene_id, shadows=False), scenes)
    shadowed = rgb(request(scene_id, shadows=True), scenes)
    cls = stable_classes(classify, 64)
    under, holes, sunny = cls == 2, cls == 3, (cls == 1) | (cls == 3)
    assert under.sum() > 100 and holes.sum() > 100
    unlit = srgb8(AMBIENT * ALBEDO)
    assert np.abs(lit[under] - unlit).min() > 20  # the sun does reach there unshadowed
    assert np.abs(shadowed[under] - unlit).max() <= 1
    assert np.abs(shadowed[sunny] - lit[sunny]).max() <= 1
