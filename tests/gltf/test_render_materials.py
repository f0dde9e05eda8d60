"""What each material input of the glTF program does, one at a time, on a quad straight
ahead of the probe (-Z face centre): metallicRoughness, normal maps and their handedness,
occlusion, COLOR_0, BLEND order, double-sided lighting, the default material."""

from __future__ import annotations

from typing import Any

import numpy as np

from tests.gltf import raycast as rc
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import render_levels

N = 16
TOWARDS_EYE = (0.0, 0.0, -1.0)  # light travelling -Z lights the quad's front (+Z) head on
# KHR lights shine along their node's -Z; this turns -Z into +X (a light from -X).
FROM_MINUS_X = (0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5))


def _quad(
    b: GltfBuilder,
    mat: int | None,
    z: float = -2.0,
    size: float = 2.0,
    tangents: np.ndarray | None = None,
    colors: np.ndarray | None = None,
    rotation: tuple[float, ...] | None = None,
) -> None:
    pos, uv, idx = quad_arrays(size, size)
    normals = np.tile([0.0, 0.0, 1.0], (4, 1)).astype(np.float32)
    prim = b.primitive(
        pos, idx, normals=normals, uv0=uv, tangents=tangents, colors=colors, material=mat
    )
    b.add_node(mesh=b.add_mesh([prim]), translation=(0.0, 0.0, z), rotation=rotation, root=True)


def _light(
    b: GltfBuilder, rotation: tuple[float, ...] | None = None, intensity: float = 2.0
) -> None:
    b.add_light("directional", node=b.add_node(rotation=rotation, root=True), intensity=intensity)


def _texture(b: GltfBuilder, rgb: tuple[int, int, int], alpha: int = 255) -> int:
    img = np.zeros((2, 2, 4), np.uint8)
    img[..., :3], img[..., 3] = rgb, alpha
    return b.add_texture(b.add_image(img))


def _centre(b: GltfBuilder, **fields: Any) -> np.ndarray:
    """The -Z face's centre texels, as ints."""
    levels, _ = render_levels(b.glb(), N, "none", **fields)
    return levels[0][5, N // 2 - 2 : N // 2 + 2, N // 2 - 2 : N // 2 + 2, :3].astype(np.int64)


def test_metallic_roughness_texture_reads_g_and_b() -> None:
    """Roughness = factor * G, metallic = factor * B: a texture of (., 128, 64) renders
    like factors 128/255 and 64/255."""
    out = []
    for use_texture in (True, False):
        b = GltfBuilder()
        if use_texture:
            info = b.tex(_texture(b, (255, 128, 64)))
            mat = b.add_material(base_color=(0.9, 0.5, 0.3, 1), metallic_roughness_texture=info)
        else:
            mat = b.add_material(base_color=(0.9, 0.5, 0.3, 1), metallic=64 / 255,
                                 roughness=128 / 255)  # fmt: skip
        _quad(b, mat)
        _light(b, rotation=(np.sin(0.2), 0.0, 0.0, np.cos(0.2)))
        out.append(_centre(b))
    assert np.abs(out[0] - out[1]).max() <= 1
    assert out[0].max() > 20


def _lit_by_normal_map(rgb: tuple[int, int, int], w: float, light: tuple[float, ...]) -> float:
    b = GltfBuilder()
    info = b.tex(_texture(b, rgb))
    mat = b.add_material(base_color=(0.8, 0.8, 0.8, 1), metallic=0.0, roughness=1.0,
                         normal_texture=info)  # fmt: skip
    tangents = np.tile([1.0, 0.0, 0.0, w], (4, 1)).astype(np.float32)
    _quad(b, mat, tangents=tangents)
    _light(b, rotation=light)
    return float(_centre(b).mean())


def test_normal_map_tilts_the_normal_along_the_tangent_frame() -> None:
    flat = _lit_by_normal_map((128, 128, 255), 1.0, FROM_MINUS_X)
    assert flat < 5  # grazing: the flat quad is barely lit by a light along its plane
    # The normal (1, 0, 1)/sqrt(2) in tangent space leans towards +X = the tangent: the
    # light travelling +X comes from -X, so a normal leaning to -X is lit, +X is not.
    towards_minus_x = _lit_by_normal_map((37, 128, 218), 1.0, FROM_MINUS_X)
    towards_plus_x = _lit_by_normal_map((218, 128, 218), 1.0, FROM_MINUS_X)
    assert towards_minus_x > 60 and towards_plus_x < 5
    # Bitangent = cross(N, T) * w: w = -1 flips a normal map's green axis.
    # glTF: green follows the bitangent cross(N, T) * w = +Y for w = 1. A light going +Y
    # (from -Y) lights a normal leaning to -Y, i.e. green below 128 when w = 1.
    from_minus_y = (np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5))  # turns -Z into +Y
    assert _lit_by_normal_map((128, 37, 218), 1.0, from_minus_y) > 60
    assert _lit_by_normal_map((128, 37, 218), -1.0, from_minus_y) < 5


def test_occlusion_darkens_only_the_ambient_term() -> None:
    def render(strength: float | None, ambient: float, lit: bool) -> np.ndarray:
        b = GltfBuilder()
        occ = b.tex(_texture(b, (0, 0, 0)), strength=strength) if strength is not None else None
        mat = b.add_material(base_color=(0.8, 0.8, 0.8, 1), metallic=0.0, occlusion_texture=occ)
        _quad(b, mat)
        if lit:
            _light(b)
        return _centre(b, scene={"ambient": [ambient] * 3})

    assert render(1.0, 0.5, False).max() == 0  # fully occluded: no ambient
    half, none = render(0.5, 0.5, False), render(None, 0.5, False)
    # Linear ambient * 0.8 * (1 - 0.5): sRGB of 0.2 vs 0.4.
    assert np.abs(half - rc.linear_to_srgb8(np.array(0.2))).max() <= 1
    assert np.abs(none - rc.linear_to_srgb8(np.array(0.4))).max() <= 1
    assert np.array_equal(render(1.0, 0.0, True), render(None, 0.0, True))


def test_vertex_colours_multiply_the_base_colour() -> None:
    b = GltfBuilder()
    info = b.tex(_texture(b, (255, 255, 255)))
    mat = b.add_material(base_color=(1, 0.5, 1, 1), base_color_texture=info, unlit=True)
    _quad(b, mat, colors=np.tile([0.5, 1.0, 0.25], (4, 1)).astype(np.float32))
    got = _centre(b)
    want = rc.linear_to_srgb8(np.array([0.5, 0.5, 0.25]))
    assert np.abs(got - want).max() <= 1


def test_blend_draws_back_to_front_over_the_opaque_scene() -> None:
    """Two half-transparent unlit quads written front first: the front one must still be
    blended last, over the back one, over the sky; an opaque quad in front hides a part."""
    b = GltfBuilder()
    red = b.add_material(base_color=(1, 0, 0, 0.5), alpha_mode="BLEND", unlit=True)
    green = b.add_material(base_color=(0, 1, 0, 0.5), alpha_mode="BLEND", unlit=True)
    _quad(b, red, z=-2.0)  # front
    _quad(b, green, z=-3.0, size=4.0)  # back
    sky = 0.2
    got = _centre(b, scene={"background": {"type": "color", "color": [sky] * 3}})
    back = np.array([0.0, 1.0, 0.0]) * 0.5 + sky * 0.5
    want = np.array([1.0, 0.0, 0.0]) * 0.5 + back * 0.5
    assert np.abs(got - rc.linear_to_srgb8(want)).max() <= 1
    # An opaque quad between the eye and both blended ones covers them.
    opaque = b.add_material(base_color=(0, 0, 1, 1), unlit=True)
    _quad(b, opaque, z=-1.0, size=0.5)
    got = _centre(b, scene={"background": {"type": "color", "color": [sky] * 3}})
    assert np.abs(got - rc.linear_to_srgb8(np.array([0.0, 0.0, 1.0]))).max() <= 1


def test_back_of_a_double_sided_quad_is_lit_with_its_normal_flipped() -> None:
    def render(double: bool, turned: bool) -> np.ndarray:
        b = GltfBuilder()
        mat = b.add_material(base_color=(0.7, 0.6, 0.5, 1), metallic=0.0, double_sided=double)
        _quad(b, mat, rotation=(0.0, 1.0, 0.0, 0.0) if turned else None)
        _light(b)
        return _centre(b)

    front = render(False, False)
    assert front.min() > 50
    assert np.array_equal(render(True, True), front)  # its back, lit as a front
    assert render(False, True).max() == 0  # culled: the black sky


def test_primitive_without_material_gets_the_default_material() -> None:
    b = GltfBuilder()
    _quad(b, None)
    _light(b)
    got = _centre(b)
    # Default: white, metallic 1, roughness 1; a lit metal shows some grey.
    assert got.min() > 0 and np.ptp(got) <= 2


def test_mipmaps_are_built_when_the_sampler_asks_for_them() -> None:
    """A fine black-and-white checker seen from far: a mipmapped min filter averages it
    (in linear light, 0.5), a plain one picks single texels (black or white)."""
    from tests.gltf.builder import LINEAR, LINEAR_MIPMAP_LINEAR, NEAREST

    img = np.zeros((64, 64, 4), np.uint8)
    img[..., 3] = 255
    img[(np.indices((64, 64)).sum(axis=0) % 2) == 1, :3] = 255
    out = {}
    for name, min_filter in (("mip", LINEAR_MIPMAP_LINEAR), ("plain", NEAREST)):
        b = GltfBuilder()
        tex = b.add_texture(b.add_image(img), b.add_sampler(mag=LINEAR, min=min_filter))
        mat = b.add_material(base_color_texture=b.tex(tex), unlit=True)
        _quad(b, mat, z=-4.0, size=4.0)  # 64 texels across ~8 face texels
        out[name] = _centre(b)
    grey = int(rc.linear_to_srgb8(np.array(0.5)))
    assert np.abs(out["mip"] - grey).max() <= 6
    assert set(np.unique(out["plain"])) <= {0, 255}
