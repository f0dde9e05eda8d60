"""KHR_materials_ior, _specular, _clearcoat and _sheen on a ground plane under one
directional light, seen at every angle from straight down to 75 degrees: texel by texel
the numpy model of tests/gltf/layers_reference.py (written from the specs), and each
extension moves the render far from the core material's (so the comparison can fail)."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import numpy as np
import pytest

from renderer.gltf import import_gltf
from tests.analytic import srgb8, texel_directions
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.layers_reference import Mat, radiance, split_sum
from tests.gltf.render_probe import render_levels
from tests.readers import gltf_validator

N = 24
TO_LIGHT = np.array([0.5, 1.0, 0.3]) / np.linalg.norm([0.5, 1.0, 0.3])
INTENSITY = 2.0


def _rotation_from_minus_z(d: np.ndarray) -> tuple[float, float, float, float]:
    """The quaternion turning -Z into the unit vector d (a KHR light's travel direction)."""
    a = np.array([0.0, 0.0, -1.0])
    axis = np.cross(a, d)
    w = 1.0 + float(np.dot(a, d))
    q = np.array([*axis, w])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _extensions(m: Mat) -> dict[str, dict[str, Any]]:
    exts: dict[str, dict[str, Any]] = {}
    if m.ior != 1.5:
        exts["KHR_materials_ior"] = {"ior": m.ior}
    if m.specular != 1.0 or m.specular_color != (1.0, 1.0, 1.0):
        exts["KHR_materials_specular"] = {
            "specularFactor": m.specular,
            "specularColorFactor": list(m.specular_color),
        }
    if m.clearcoat:
        exts["KHR_materials_clearcoat"] = {
            "clearcoatFactor": m.clearcoat,
            "clearcoatRoughnessFactor": m.clearcoat_roughness,
        }
    if max(m.sheen_color):
        exts["KHR_materials_sheen"] = {
            "sheenColorFactor": list(m.sheen_color),
            "sheenRoughnessFactor": m.sheen_roughness,
        }
    return exts


def plane_glb(m: Mat) -> bytes:
    b = GltfBuilder()
    mat = b.add_material(
        base_color=(*m.base, 1.0),
        metallic=m.metallic,
        roughness=m.roughness,
        extensions=_extensions(m),
    )
    pos, uv, idx = quad_arrays(40.0, 40.0)
    normals = np.tile([0.0, 0.0, 1.0], (4, 1)).astype(np.float32)
    prim = b.primitive(pos, idx, normals=normals, uv0=uv, material=mat)
    turn = (-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))  # +Z up to +Y
    b.add_node(mesh=b.add_mesh([prim]), translation=(0.0, -1.0, 0.0), rotation=turn, root=True)
    light = b.add_node(rotation=_rotation_from_minus_z(-TO_LIGHT), root=True)
    b.add_light("directional", node=light, intensity=INTENSITY)
    return b.glb()


def render_plane(m: Mat) -> tuple[np.ndarray, list[str]]:
    data = plane_glb(m)
    levels, _ = render_levels(data, N, "fov", scene={"bounces": 0, "sky_light": 0.0})
    return levels[0][..., :3].astype(np.int64), import_gltf(data).warnings


def expected(m: Mat) -> tuple[np.ndarray, np.ndarray]:
    """(sRGB8 reference, mask of the texels seeing the plane within 75 degrees)."""
    d = texel_directions(N, "fov")
    hit = d[..., 1] < -math.cos(math.radians(75))
    n = np.broadcast_to([0.0, 1.0, 0.0], d.shape)
    want = INTENSITY * radiance(n, -d, np.broadcast_to(TO_LIGHT, d.shape), m)
    return srgb8(want), hit


CASES = {
    "core": Mat(),
    "ior-2.2": Mat(base=(0.1, 0.1, 0.1), ior=2.2, roughness=0.5),
    "ior-1.2": Mat(base=(0.1, 0.1, 0.1), ior=1.2, roughness=0.5),
    "specular-colour": Mat(
        base=(0.2, 0.2, 0.2), roughness=0.5, specular=0.7, specular_color=(1.0, 0.3, 2.0), ior=1.8
    ),  # fmt: skip
    "specular-0": Mat(base=(0.5, 0.3, 0.2), specular=0.0),
    "clearcoat": Mat(
        base=(0.6, 0.1, 0.1), roughness=0.5, clearcoat=1.0, clearcoat_roughness=0.3
    ),  # fmt: skip
    "clearcoat-half-on-metal": Mat(
        base=(0.9, 0.6, 0.3), metallic=1.0, roughness=0.5, clearcoat=0.5, clearcoat_roughness=0.2
    ),  # fmt: skip
    "sheen": Mat(
        base=(0.2, 0.2, 0.5), roughness=0.5, sheen_color=(1.0, 0.8, 0.4), sheen_roughness=0.5
    ),  # fmt: skip
    "sheen-smooth": Mat(
        base=(0.3, 0.3, 0.3), roughness=0.5, sheen_color=(1.0, 1.0, 1.0), sheen_roughness=0.3
    ),  # fmt: skip
}


@pytest.mark.parametrize("name", list(CASES))
def test_layered_plane_is_the_spec_model(name: str) -> None:
    m = CASES[name]
    got, warnings = render_plane(m)
    want, hit = expected(m)
    assert hit.sum() > 1000
    steps = np.abs(got - want)[hit]
    print(f"{name}: 8-bit steps from the reference max {steps.max()} mean {steps.mean():.2f}")
    assert not [w for w in warnings if "KHR_materials" in w]
    assert np.percentile(steps, 99) <= 2 and steps.max() <= 4, (name, steps.max())
    if name != "core":  # not vacuous: the extension changes what the core would draw
        core = {k: v for k, v in asdict(m).items() if k in ("base", "metallic", "roughness")}
        plain, _ = expected(Mat(**core))
        assert np.abs(plain - want)[hit].max() >= 10


def _glass_over_backdrop(glass: dict[str, Any], behind: tuple[float, float, float]) -> bytes:
    """An unlit backdrop of colour `behind` at z = -4 seen through a quad at z = -2."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays(2.0, 2.0)
    normals = np.tile([0.0, 0.0, 1.0], (4, 1)).astype(np.float32)
    back = b.add_material(base_color=(*behind, 1.0), unlit=True)
    for mat, z, size in ((b.add_material(**glass), -2.0, 1.0), (back, -4.0, 4.0)):
        prim = b.primitive(pos * size, idx, normals=normals, uv0=uv, material=mat)
        b.add_node(mesh=b.add_mesh([prim]), translation=(0.0, 0.0, z), root=True)
    return b.glb()


@pytest.mark.parametrize("volume", [False, True])
def test_transmission_filters_what_is_behind(volume: bool) -> None:
    """Straight ahead (n.v = 1, no light, black sky) the glass shows only the backdrop,
    times base * (1 - metallic) * transmission * (1 - (F0 A + B)) (the spec's btdf under
    fresnel_mix, split-sum at n.v), and with KHR_materials_volume times
    attenuationColor^(thickness / attenuationDistance)."""
    base, behind, tr, rough, ior = (0.9, 0.6, 0.3), (0.5, 0.8, 1.0), 0.8, 0.3, 1.7
    exts: dict[str, dict[str, Any]] = {
        "KHR_materials_transmission": {"transmissionFactor": tr},
        "KHR_materials_ior": {"ior": ior},
    }
    colour, thickness, distance = np.array([0.4, 0.9, 0.7]), 0.5, 0.8
    if volume:
        exts["KHR_materials_volume"] = {
            "thicknessFactor": thickness,
            "attenuationDistance": distance,
            "attenuationColor": colour.tolist(),
        }
    glass = {"base_color": (*base, 1.0), "metallic": 0.0, "roughness": rough, "extensions": exts}
    data = _glass_over_backdrop(glass, behind)
    levels, _ = render_levels(data, N, "fov", scene={"bounces": 0, "sky_light": 0.0})
    got = levels[0][5, N // 2 - 2 : N // 2 + 2, N // 2 - 2 : N // 2 + 2, :3].astype(np.int64)
    a, b_ = split_sum(0.999, rough)
    f0 = ((ior - 1) / (ior + 1)) ** 2
    t = np.asarray(base) * tr * (1 - (f0 * a + b_))
    if volume:
        t = t * colour ** (thickness / distance)
    want = srgb8(t * np.asarray(behind))
    assert np.abs(got - want).max() <= 2, (got[0, 0], want)
    assert not [w for w in import_gltf(data).warnings if "ignored" in w]
    # Not vacuous: an opaque quad (or no filtering) is far from it.
    assert np.abs(srgb8(np.asarray(behind)) - want).min() >= 20


def test_the_generated_assets_pass_the_khronos_validator() -> None:
    """One file per extension these tests render (each node start costs a second)."""
    glass = {
        "base_color": (0.9, 0.6, 0.3, 1.0),
        "extensions": {
            "KHR_materials_transmission": {"transmissionFactor": 0.8},
            "KHR_materials_volume": {
                "thicknessFactor": 0.5,
                "attenuationDistance": 0.8,
                "attenuationColor": [0.4, 0.9, 0.7],
            },
        },
    }
    files = [plane_glb(CASES[k]) for k in ("specular-colour", "clearcoat", "sheen")]
    files.append(_glass_over_backdrop(glass, (0.5, 0.8, 1.0)))
    for data in files:
        report = gltf_validator(data)
        assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
