"""Back-face culling of closed objects and the near-to-far draw order change speed, not the
picture: on these scenes the image equals drawing every triangle two-sided in request order.
(In general a silhouette texel can differ where a back face used to win an exact depth tie;
a review found 2 such texels in 150 random scenes.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from renderer.demo import bench_scene
from renderer.render.face_render import get_renderer
from renderer.render.geometry import NEAR_CORNER, build_geometry
from renderer.validate import validate_request
from tests.scenes import edge_scene, markers_scene

PX, NX, PY, NY, PZ, NZ = range(6)
BLACK_SKY = {"type": "color", "color": [0, 0, 0]}


def render_both(req_dict: dict) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    req = validate_request(req_dict)
    renderer = get_renderer()
    plain = build_geometry(req.scene)  # request order, nothing culled
    assert plain.one_sided == 0
    ordered = build_geometry(req.scene, req.position, req.near)
    return renderer.render(req, plain), renderer.render(req, ordered), ordered.one_sided


@pytest.mark.parametrize(
    ("scene", "extra"),
    [
        (bench_scene(), {"size": 96}),
        (edge_scene(), {"size": 64, "seam": "none"}),
        (edge_scene(3), {"size": 32, "samples": 4}),
        (edge_scene(5), {"size": 32, "format": "ktx2", "mipmaps": True}),
        (markers_scene(), {"size": 48, "format": "ktx2", "pixel": "rgba16f"}),
    ],
)
def test_culling_and_order_leave_the_image_unchanged(scene: dict, extra: dict) -> None:
    # Shadows off: the shadow atlas is drawn from the same ordered geometry, and a depth tie
    # in the light's view moved one or two bench-scene texels by one step. The claim here is
    # about the camera pass.
    scene = {**scene, "lights": [{**light, "shadows": False} for light in scene.get("lights", [])]}
    plain, ordered, one_sided = render_both({"position": [0, 1.5, 0], "scene": scene, **extra})
    assert one_sided > 0  # the test covers the culled path
    for a, b in zip(plain, ordered, strict=True):
        np.testing.assert_array_equal(a, b)


def room(kind: str, eye_offset: float) -> dict:
    """A closed object of colour (0.5, 0.25, 0.75) around or in front of the probe."""
    material = {"color": [0, 0, 0], "emissive": [0.5, 0.25, 0.75]}
    if kind == "sphere":
        obj = {"type": "sphere", "center": [0, 0, 0], "radius": 3.0, "material": material}
        obj["center"] = [3.0 + eye_offset, 0, 0]  # surface at x = -eye_offset
    else:
        obj = {"type": "box", "center": [3.0 + eye_offset, 0, 0], "size": [6, 6, 6]}
        obj["material"] = material
    return {
        "size": 16,
        "near": 0.05,
        "format": "ktx2",
        "pixel": "rgba16f",
        # sky_light 0: the inside's own emission, not its reflection in itself
        "scene": {
            "background": BLACK_SKY,
            "ambient": [0, 0, 0],
            "sky_light": 0.0,
            "objects": [obj],
        },
    }


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_a_probe_inside_a_closed_object_sees_its_inside(kind: str) -> None:
    req = validate_request(room(kind, -1.0))  # eye 1 m inside
    geometry = build_geometry(req.scene, req.position, req.near)
    assert geometry.one_sided == 0
    (level,) = get_renderer().render(req, geometry)
    inside = np.broadcast_to([0.5, 0.25, 0.75], level[..., :3].shape)
    np.testing.assert_allclose(level[..., :3].astype(np.float64), inside, atol=1e-3)


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_near_plane_clipping_into_a_closed_object_shows_its_inside(kind: str) -> None:
    # Outside by less than the near plane reaches: the near wall is clipped away and the
    # far inside shows through, as with two-sided drawing; culling would show the sky.
    req = validate_request(room(kind, 0.5 * 0.05))
    geometry = build_geometry(req.scene, req.position, req.near)
    assert geometry.one_sided == 0
    (level,) = get_renderer().render(req, geometry)
    n = level.shape[1]
    np.testing.assert_allclose(
        level[PX, n // 2, n // 2, :3].astype(np.float64), [0.5, 0.25, 0.75], atol=1e-3
    )


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_closed_objects_are_culled_only_beyond_the_near_plane_reach(kind: str) -> None:
    margin = NEAR_CORNER * 0.05
    near = validate_request(room(kind, 0.99 * margin))
    far = validate_request(room(kind, 1.01 * margin + 1e-6))
    assert build_geometry(near.scene, near.position, near.near).one_sided == 0
    geometry = build_geometry(far.scene, far.position, far.near)
    assert geometry.one_sided == len(geometry.indices)


def test_closed_objects_come_first_then_near_to_far_with_enclosing_objects_last() -> None:
    material = {"color": [1, 1, 1]}
    scene = {
        "objects": [
            {"type": "plane", "center": [0, 0, 0], "size": [40, 40], "material": material},
            {"type": "sphere", "center": [0, 1, -9], "radius": 0.5, "material": material},
            {"type": "box", "center": [0, 1, 3], "size": [1, 1, 1], "material": material},
            {
                "type": "mesh",
                "positions": [[5, 0, 0], [6, 0, 0], [5, 1, 0]],
                "indices": [[0, 1, 2]],
                "material": material,
            },
        ]
    }
    req = validate_request({"position": [0, 1, 0], "scene": scene})
    geometry = build_geometry(req.scene, req.position, req.near)
    tris = geometry.vertices[geometry.indices.reshape(-1, 3)[:, 0], :3]
    box_tris, sphere_tris = 12, len(tris) - 12 - 2 - 1
    assert geometry.one_sided == 3 * (box_tris + sphere_tris)
    first = [tuple(np.round(t, 3)) for t in tris[[0, box_tris, box_tris + sphere_tris, -1]]]
    assert math.dist(first[0], (0, 1, 3)) < 1.0  # the box (3 m) before the sphere (9 m)
    assert math.dist(first[1], (0, 1, -9)) <= 0.5 + 1e-4
    assert first[2][0] >= 5  # then the mesh, two-sided
    assert abs(first[3][1]) < 1e-6  # the ground, which holds the eye, last


def test_a_failed_culled_draw_does_not_leave_culling_on(monkeypatch: pytest.MonkeyPatch) -> None:
    import moderngl

    import renderer.render.scene_draw as sd

    renderer = get_renderer()
    culled = validate_request(room("sphere", 1.0))  # the sphere is seen from outside: culled
    real_draw = sd.SceneDraw.draw

    def failing(self: sd.SceneDraw, ctx: moderngl.Context) -> None:
        real_render = self.vao.render

        def boom(*args: object, **kwargs: object) -> None:
            raise RuntimeError("simulated GL failure")

        monkeypatch.setattr(self.vao, "render", boom)
        try:
            real_draw(self, ctx)
        finally:
            monkeypatch.setattr(self.vao, "render", real_render)

    monkeypatch.setattr(sd.SceneDraw, "draw", failing)
    with pytest.raises(RuntimeError):
        renderer.render(culled)
    monkeypatch.undo()
    # A plane seen from behind (its winding faces away) must still be drawn two-sided.
    plane = {"type": "plane", "center": [2, 0, 0], "normal": [1, 0, 0], "size": [4, 4]}
    plane["material"] = {"color": [0, 0, 0], "emissive": [1, 0, 0]}
    req = validate_request(
        {"size": 8, "scene": {"background": BLACK_SKY, "ambient": [0, 0, 0], "objects": [plane]}}
    )
    (level,) = renderer.render(req)
    assert tuple(level[PX, 4, 4, :3]) == (255, 0, 0)
