"""Textured emissive and unlit quads under nested node transforms, written with the test
builder, imported, rendered on black with no lights, and compared texel by texel with the
numpy ray cast (raycast.py): node transforms, mirrored nodes, culling, MASK, both UV sets,
KHR_texture_transform and sampler wrap modes and filters."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from tests.analytic import shared_texels
from tests.gltf import raycast as rc
from tests.gltf.builder import (
    CLAMP,
    LINEAR,
    MIRROR,
    NEAREST,
    REPEAT,
    GltfBuilder,
    quad_arrays,
)
from tests.gltf.render_probe import render_levels

N = 40


def _checker(h: int = 4, w: int = 4, seed: int = 1, alpha: bool = False) -> np.ndarray:
    """Distinct, saturated texel colours (nearest sampling errors show as wrong colours)."""
    rng = np.random.default_rng(seed)
    img = rng.integers(40, 256, size=(h, w, 4), dtype=np.uint8)
    img[..., 3] = 255
    if alpha:
        img[..., 3] = np.where(rng.random((h, w)) < 0.5, 30, 230)
    return img


def _compare(
    got: np.ndarray, quads: list[rc.Quad], eye: tuple[float, float, float], seam: str, tol: int
) -> None:
    n = got.shape[1]
    want, ambiguous = rc.reference(quads, eye, n, seam)
    diff = np.abs(got[..., :3].astype(np.int64) - want).max(axis=-1)
    compared = ~ambiguous
    assert compared.mean() > 0.8, "too few texels are unambiguous for the test to mean much"
    lit = compared & (want.max(axis=-1) > 0)
    assert lit.sum() > 0.01 * 6 * n * n, "the quads cover too little of the probe"
    bad = compared & (diff > tol)
    assert not bad.any(), (
        f"{bad.sum()} texels differ from the ray cast by more than {tol}, max "
        f"{diff[compared].max()}; first (face, row, col): {np.argwhere(bad)[:5].tolist()}"
    )
    assert np.all(got[..., 3] == 255)


class Scene:
    """Builds the same quads twice: as glTF (builder) and as ray-cast Quads."""

    def __init__(self) -> None:
        self.b = GltfBuilder()
        self.quads: list[rc.Quad] = []

    def quad(
        self,
        matrix: np.ndarray,
        node: int,
        *,
        size: tuple[float, float] = (1.0, 1.0),
        image: np.ndarray | None = None,
        uv1: np.ndarray | None = None,
        texcoord: int = 0,
        transform: dict[str, Any] | None = None,
        wrap: tuple[int, int] = (REPEAT, REPEAT),
        nearest: bool = True,
        double_sided: bool = False,
        cutoff: float | None = None,
        unlit: bool = False,
        factor: tuple[float, float, float] = (1.0, 1.0, 1.0),
        uv_scale: float = 1.0,
    ) -> None:
        """A quad mesh on glTF node `node` (whose world matrix the test computes: `matrix`)."""
        pos, uv, idx = quad_arrays(*size)
        uv = uv * uv_scale
        img = image if image is not None else _checker(seed=len(self.quads) + 1)
        filt = NEAREST if nearest else LINEAR
        sampler = self.b.add_sampler(mag=filt, min=filt, wrap_s=wrap[0], wrap_t=wrap[1])
        tex = self.b.add_texture(self.b.add_image(img), sampler)
        info = self.b.tex(tex, texcoord=texcoord, transform=transform)
        common: dict[str, Any] = {
            "double_sided": double_sided,
            "alpha_mode": "MASK" if cutoff is not None else None,
            "alpha_cutoff": cutoff,
        }
        if unlit:
            mat = self.b.add_material(
                base_color=(*factor, 1.0), base_color_texture=info, unlit=True, **common
            )
        else:
            mat = self.b.add_material(
                base_color=(0, 0, 0, 1), emissive=factor, emissive_texture=info, **common
            )
        prim = self.b.primitive(pos, idx, uv0=uv, uv1=uv1, material=mat)
        self.b.doc["nodes"][node]["mesh"] = self.b.add_mesh([prim])
        xf = np.eye(3)
        if transform is not None:
            xf = rc.texture_transform(
                tuple(transform.get("offset", (0, 0))),
                transform.get("rotation", 0.0),
                tuple(transform.get("scale", (1, 1))),
            )
        self.quads.append(
            rc.Quad(
                pos.astype(np.float64),
                [uv.astype(np.float64), (uv1 if uv1 is not None else uv).astype(np.float64)],
                img,
                matrix,
                texcoord,
                xf,
                wrap,
                nearest,
                factor,
                double_sided,
                cutoff,
            )
        )

    def render(self, n: int = N, seam: str = "fov", **fields: Any) -> np.ndarray:
        levels, _ = render_levels(self.b.glb(), n, seam, **fields)
        return levels[0]


def _nested_scene() -> Scene:
    """Three levels of nodes (TRS, TRS, matrix), quads on every level, some across cube
    edges and corners."""
    s = Scene()
    r_root = (0.0, np.sin(0.3), 0.0, np.cos(0.3))
    r_mid = (np.sin(0.2), 0.0, np.sin(0.1), np.sqrt(1 - np.sin(0.2) ** 2 - np.sin(0.1) ** 2))
    leaf = rc.trs((0.4, -0.3, 0.5), (0, 0, np.sin(0.4), np.cos(0.4)), (1.5, 0.8, 1.0))
    m_root = rc.trs((0.2, 0.1, -0.3), r_root)
    m_mid = m_root @ rc.trs((0.0, 0.0, -3.0), r_mid, (1.2, 1.2, 1.2))
    root = s.b.add_node(translation=(0.2, 0.1, -0.3), rotation=r_root, root=True)
    mid = s.b.add_node(translation=(0.0, 0.0, -3.0), rotation=r_mid, scale=(1.2, 1.2, 1.2))
    tip = s.b.add_node(matrix=leaf)
    s.b.doc["nodes"][root]["children"] = [mid]
    s.b.doc["nodes"][mid]["children"] = [tip]
    s.quad(m_mid, mid, size=(2.0, 1.5))
    s.quad(m_mid @ leaf, tip, size=(1.0, 1.0))
    # A quad facing the eye across the +X/+Z edge and one across a corner, on the root.
    for direction, seed in (((1.0, 0.0, 1.0), 3), ((-1.0, 1.0, 1.0), 4)):
        d = np.asarray(direction) / np.linalg.norm(direction)
        yaw = np.arctan2(d[0], d[2])  # turn +Z (the quad's front) towards d
        pitch = -np.arcsin(d[1])
        q_yaw = (0.0, np.sin(yaw / 2), 0.0, np.cos(yaw / 2))
        q_pitch = (np.sin(pitch / 2), 0.0, 0.0, np.cos(pitch / 2))
        m_local = rc.trs(tuple(2.5 * d), q_yaw) @ rc.trs(rotation=q_pitch)
        node = s.b.add_node(matrix=m_local)
        s.b.doc["nodes"][root].setdefault("children", []).append(node)
        s.quad(m_root @ m_local, node, size=(2.0, 2.0), image=_checker(3, 5, seed))
    return s


@pytest.mark.parametrize("seam", ["fov", "none"])
def test_nested_transforms_match_the_ray_cast(seam: str) -> None:
    s = _nested_scene()
    _compare(s.render(seam=seam), s.quads, (0.0, 0.0, 0.0), seam, tol=1)


def test_probe_away_from_the_origin_and_seams_at_every_level() -> None:
    s = _nested_scene()
    eye = (0.3, -0.2, 0.4)
    levels, _ = render_levels(s.b.glb(), 32, "fov", position=list(eye), mipmaps=True)
    _compare(levels[0], s.quads, eye, "fov", tol=1)
    for level in levels:
        if level.shape[1] < 2:
            continue
        for group in shared_texels(level.shape[1]):
            values = {tuple(level[t]) for t in group}
            assert len(values) == 1, f"seam at level {level.shape[1]}: {values}"


def test_mirrored_nodes_flip_the_front_face() -> None:
    """A negative determinant mirrors the geometry and turns its front around: the quad
    under the mirror in x faces the eye and shows (mirrored); the one mirrored in z turns
    its back to the eye and is culled."""
    s = Scene()
    turn_back = (0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5))  # +Z to +X: faces the eye from -X
    shown = s.b.add_node(translation=(0.0, 0.0, -2.0), scale=(-1.0, 1.0, 1.0), root=True)
    s.quad(rc.trs((0.0, 0.0, -2.0), scale=(-1.0, 1.0, 1.0)), shown, size=(1.5, 1.0))
    # Mirrored in z at z = +2: its front turns from +Z (away from the eye) to -Z: shown.
    back = s.b.add_node(translation=(0.0, 0.0, 2.0), scale=(1.0, 1.0, -1.0), root=True)
    s.quad(rc.trs((0.0, 0.0, 2.0), scale=(1.0, 1.0, -1.0)), back, size=(1.5, 1.0))
    # At x = +2 turned to face the eye, then mirrored along its normal: it turns away and
    # is culled. (A mirror within its plane keeps the front where it was.)
    turn = (0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5))
    away = s.b.add_node(
        translation=(2.0, 0.0, 0.0), rotation=turn, scale=(1.0, 1.0, -1.0), root=True
    )
    s.quad(rc.trs((2.0, 0.0, 0.0), turn, (1.0, 1.0, -1.0)), away, size=(1.5, 1.0))
    inplane = s.b.add_node(
        translation=(-2.0, 0.0, 0.0), rotation=turn_back, scale=(1.0, -1.0, 1.0), root=True
    )
    s.quad(rc.trs((-2.0, 0.0, 0.0), turn_back, (1.0, -1.0, 1.0)), inplane, size=(1.5, 1.0))
    got = s.render()
    _compare(got, s.quads, (0.0, 0.0, 0.0), "fov", tol=1)
    assert got[5, :, :, :3].max() > 0 and got[4, :, :, :3].max() > 0  # -Z and +Z show
    assert got[0, :, :, :3].max() == 0  # +X: its back is turned, culled
    assert got[1, :, :, :3].max() > 0  # -X: mirrored within its plane, still facing us


def test_single_sided_quads_are_culled_from_behind_double_sided_are_not() -> None:
    s = Scene()
    # At z = +2 with their fronts along +Z: the eye sees their backs.
    one = s.b.add_node(translation=(-1.0, 0.0, 2.0), root=True)
    s.quad(rc.trs((-1.0, 0.0, 2.0)), one, size=(1.2, 1.2))
    two = s.b.add_node(translation=(1.0, 0.0, 2.0), root=True)
    s.quad(rc.trs((1.0, 0.0, 2.0)), two, size=(1.2, 1.2), double_sided=True)
    got = s.render()
    _compare(got, s.quads, (0.0, 0.0, 0.0), "fov", tol=1)
    _, which, _ = rc.cast(s.quads, (0, 0, 0), rc.texel_directions(N, "fov"))
    assert (which == 1).sum() > 50 and not (which == 0).any()


def test_mask_cuts_holes_where_alpha_is_below_the_cutoff() -> None:
    s = Scene()
    node = s.b.add_node(translation=(0.0, 0.0, -1.5), root=True)
    s.quad(
        rc.trs((0.0, 0.0, -1.5)),
        node,
        size=(2.0, 2.0),
        image=_checker(4, 4, 9, alpha=True),
        cutoff=0.5,
        unlit=True,  # MASK reads the base colour's alpha
    )
    got = s.render()
    _compare(got, s.quads, (0.0, 0.0, 0.0), "fov", tol=1)
    assert (got[5, :, :, :3].max(axis=-1) == 0).sum() > 100  # the holes show the black sky


def test_second_uv_set_and_unlit_base_colour() -> None:
    s = Scene()
    uv1 = np.array([[0.25, 0.0], [0.75, 0.25], [1.0, 1.0], [0.0, 0.75]], np.float32)
    a = s.b.add_node(translation=(0.0, 0.0, -2.0), root=True)
    s.quad(rc.trs((0.0, 0.0, -2.0)), a, size=(2.0, 2.0), uv1=uv1, texcoord=1)
    b = s.b.add_node(translation=(0.0, 0.0, 2.0), rotation=(0.0, 1.0, 0.0, 0.0), root=True)
    s.quad(
        rc.trs((0.0, 0.0, 2.0), (0.0, 1.0, 0.0, 0.0)),
        b,
        size=(2.0, 2.0),
        unlit=True,
        factor=(1.0, 0.5, 0.8),
    )
    _compare(s.render(), s.quads, (0.0, 0.0, 0.0), "fov", tol=1)


@pytest.mark.parametrize(
    "transform",
    [
        {"offset": [0.25, -0.5]},
        {"rotation": 0.6},
        {"scale": [2.0, 0.5]},
        {"offset": [0.1, 0.3], "rotation": -1.1, "scale": [1.5, 2.5]},
    ],
)
def test_texture_transform(transform: dict[str, Any]) -> None:
    s = Scene()
    node = s.b.add_node(translation=(0.0, 0.0, -1.5), root=True)
    s.quad(rc.trs((0.0, 0.0, -1.5)), node, size=(2.0, 2.0), transform=transform)
    _compare(s.render(), s.quads, (0.0, 0.0, 0.0), "fov", tol=1)


def _setuv_order(transform: dict[str, Any]) -> np.ndarray:
    """three.js's Matrix3.setUvTransform (scale after the rotation): the order the spec's
    T * R * S is not, to show the test below can tell the two apart."""
    c, s = np.cos(transform["rotation"]), np.sin(transform["rotation"])
    (sx, sy), (ox, oy) = transform["scale"], transform["offset"]
    return np.array([[sx * c, sx * s, ox], [-sy * s, sy * c, oy], [0, 0, 1]])


def test_texture_transform_rotation_with_non_uniform_scale_per_texture_and_uv_set() -> None:
    """Two quads, each with a rotation and a non-uniform scale of its own: an emissive
    texture read through TEXCOORD_1 (a UV set unlike TEXCOORD_0) and an unlit base colour
    texture through TEXCOORD_0. Texel for texel the spec's matrix (raycast.py)."""
    s = Scene()
    uv1 = np.array([[0.2, 0.1], [0.9, 0.3], [0.7, 1.1], [-0.1, 0.8]], np.float32)
    t_emissive = {"offset": [0.3, -0.2], "rotation": 0.9, "scale": [2.5, 0.6]}
    t_base = {"offset": [-0.4, 0.1], "rotation": -0.5, "scale": [0.7, 3.0]}
    a = s.b.add_node(translation=(0.0, 0.0, -1.5), root=True)
    s.quad(rc.trs((0.0, 0.0, -1.5)), a, size=(2.0, 2.0), uv1=uv1, texcoord=1, transform=t_emissive)
    turn = (0.0, 1.0, 0.0, 0.0)  # faces the eye from +Z
    b = s.b.add_node(translation=(0.0, 0.0, 1.5), rotation=turn, root=True)
    s.quad(rc.trs((0.0, 0.0, 1.5), turn), b, size=(2.0, 2.0), unlit=True, transform=t_base)
    got = s.render()
    _compare(got, s.quads, (0.0, 0.0, 0.0), "fov", tol=1)
    # The other order would be wrong on most of what the quads show.
    want, ambiguous = rc.reference(s.quads, (0.0, 0.0, 0.0), N, "fov")
    s.quads[0].transform = _setuv_order(t_emissive)
    s.quads[1].transform = _setuv_order(t_base)
    other, _ = rc.reference(s.quads, (0.0, 0.0, 0.0), N, "fov")
    shown = ~ambiguous & (want.max(axis=-1) > 0)
    assert (np.abs(other - want).max(axis=-1)[shown] > 1).mean() > 0.5


@pytest.mark.parametrize(
    "wrap", [(REPEAT, REPEAT), (CLAMP, CLAMP), (MIRROR, MIRROR), (MIRROR, CLAMP), (CLAMP, REPEAT)]
)
def test_sampler_wrap_modes(wrap: tuple[int, int]) -> None:
    """UVs run over [-1, 2]: outside [0, 1] the wrap mode decides what shows."""
    s = Scene()
    node = s.b.add_node(translation=(0.0, 0.0, -1.2), root=True)
    s.quad(
        rc.trs((0.0, 0.0, -1.2)),
        node,
        size=(2.0, 2.0),
        wrap=wrap,
        transform={"offset": [-1.0, -1.0], "scale": [3.0, 3.0]},
    )
    _compare(s.render(N + 8), s.quads, (0.0, 0.0, 0.0), "fov", tol=1)


def test_bilinear_filtering_in_linear_light() -> None:
    """LINEAR filters between decoded (linear) texels; the GPU weights have 8 fractional
    bits, hence the tolerance."""
    s = Scene()
    node = s.b.add_node(translation=(0.0, 0.0, -1.2), root=True)
    s.quad(
        rc.trs((0.0, 0.0, -1.2)),
        node,
        size=(2.0, 2.0),
        nearest=False,
        wrap=(MIRROR, REPEAT),
        transform={"offset": [-0.5, -0.5], "scale": [2.0, 2.0]},
    )
    _compare(s.render(N + 8), s.quads, (0.0, 0.0, 0.0), "fov", tol=3)


def test_per_face_culling_of_items_changes_no_byte(monkeypatch: pytest.MonkeyPatch) -> None:
    """Items outside a face's frustum are skipped; drawing every item on every face gives
    the same bytes (one textured quad instanced all around, often across cube edges)."""
    from renderer.render.gltf_scene import DrawRange

    b = GltfBuilder()
    tex = b.add_texture(b.add_image(_checker(4, 4, 2)), b.add_sampler(mag=NEAREST, min=NEAREST))
    mat = b.add_material(base_color=(0, 0, 0, 1), emissive=(1, 1, 1), emissive_texture=b.tex(tex))
    pos, uv, idx = quad_arrays(0.8, 0.8)
    mesh = b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)])
    rng = np.random.default_rng(5)
    for _ in range(40):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        yaw, pitch = np.arctan2(d[0], d[2]), -np.arcsin(d[1])
        m = rc.trs(tuple(3.0 * d), (0.0, np.sin(yaw / 2), 0.0, np.cos(yaw / 2))) @ rc.trs(
            rotation=(np.sin(pitch / 2), 0.0, 0.0, np.cos(pitch / 2))
        )
        b.add_node(mesh=mesh, matrix=m, root=True)
    data = b.glb()
    calls: list[int] = []
    real_runs = DrawRange.runs

    def counted(self: DrawRange, eye: np.ndarray, planes: np.ndarray) -> list[tuple[int, int]]:
        runs = real_runs(self, eye, planes)
        calls.append(sum(count for _, count in runs))
        return runs

    monkeypatch.setattr(DrawRange, "runs", counted)
    culled, _ = render_levels(data, 24, "fov", mipmaps=True)
    assert max(calls) < 40 * 6 * 0.6  # each face draws well under all 40 quads
    monkeypatch.setattr(DrawRange, "runs", lambda self, eye, planes: [(self.first, self.count)])
    everything, _ = render_levels(data, 24, "fov", mipmaps=True)
    assert all(np.array_equal(x, y) for x, y in zip(culled, everything, strict=True))
