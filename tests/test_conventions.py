"""The conventions table, and GL's own cube-map lookup as an independent judge of it."""

from __future__ import annotations

import math
import re
from pathlib import Path

import moderngl
import numpy as np
import pytest

from renderer.conventions import (
    FACE_BASIS,
    FACE_NAMES,
    direction_to_face,
    face_directions,
    fov_degrees,
    half_tangent,
    lookup_scale,
    texel_coords,
)
from renderer.render.face_render import render_levels
from renderer.render.gl_context import get_context
from renderer.validate import validate_request
from tests.analytic import FACE_ORDER, gl_face_direction, srgb8, texel_directions
from tests.scenes import MARKER_COLOURS, markers_scene


def test_fov_formula_uses_half_the_size() -> None:
    for n in (2, 3, 8, 64, 256, 1024):
        s = n / 2
        assert math.isclose(fov_degrees(n, "fov"), math.degrees(2 * math.atan(s / (s - 0.5))))
        assert fov_degrees(n, "fov") > 90.0
    assert fov_degrees(256, "none") == 90.0
    with pytest.raises(ValueError):
        half_tangent(1, "fov")


@pytest.mark.parametrize("n", [2, 3, 8, 64])
def test_table(n: int) -> None:
    d = face_directions(n, "none", normalize=False)
    sc = texel_coords(n, "none")
    i, j = 0, n - 1  # left column, bottom row
    s, t = sc[i], sc[j]
    expected = [(1, -t, -s), (-1, -t, s), (s, 1, t), (s, -1, -t), (s, -t, 1), (-s, -t, -1)]
    for f, e in enumerate(expected):
        np.testing.assert_allclose(d[f, j, i], e)
    edge = texel_coords(n, "fov")
    assert edge[0] == -1.0 and edge[-1] == 1.0
    face, s2, t2 = direction_to_face(face_directions(n, "none"))
    assert (face == np.arange(6)[:, None, None]).all()
    np.testing.assert_allclose(s2, np.broadcast_to(sc[None, None, :], s2.shape), atol=1e-12)
    np.testing.assert_allclose(t2, np.broadcast_to(sc[None, :, None], t2.shape), atol=1e-12)
    assert lookup_scale(n, "fov") == (n - 1) / n


@pytest.mark.parametrize("seam", ["fov", "none"])
@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_hand_written_table_matches_the_renderer(n: int, seam: str) -> None:
    """tests/analytic.py's table (from docs/outputs.md) and renderer.conventions, entry by entry."""
    ours = texel_directions(n, seam, normalize=False)
    theirs = face_directions(n, seam, normalize=False)  # type: ignore[arg-type]
    for f, name in enumerate(FACE_ORDER):
        for j in range(n):
            for i in range(n):
                assert ours[f, j, i].tolist() == theirs[f, j, i].tolist(), (name, j, i)
    assert FACE_NAMES == ("px", "nx", "py", "ny", "pz", "nz")
    for f in range(6):  # the basis rows are the table at (0,0), and its sc and tc slopes
        fwd, right, down = FACE_BASIS[f]
        zero, one = np.zeros(()), np.ones(())
        np.testing.assert_array_equal(gl_face_direction(f, zero, zero), fwd)
        np.testing.assert_array_equal(gl_face_direction(f, one, zero) - fwd, right)
        np.testing.assert_array_equal(gl_face_direction(f, zero, one) - fwd, down)


ROOT = Path(__file__).resolve().parents[1]


def readme_glsl() -> tuple[str, str]:
    """(the lookup function, the sampling line) from the manual's GLSL snippet, verbatim."""
    text = (ROOT / "docs" / "outputs.md").read_text()
    block = re.search(r"```glsl\n(.*?)```", text, re.S)
    assert block, "docs/outputs.md has no ```glsl block"
    lines = block.group(1).splitlines()
    sample = next(line for line in lines if line.startswith("vec4 c = "))
    function = "\n".join(line for line in lines if line != sample)
    return function, sample


def sample_vs(seam: str) -> str:
    """Samples u_probe at level 0 along in_dir with the manual's code for seam 'fov'."""
    function, sample = readme_glsl()
    if seam != "fov":
        sample = "vec4 c = textureLod(u_probe, dir, float(lod));"
    return f"""
#version 330
in vec3 in_dir;
out vec4 v_color;
uniform samplerCube u_probe;
{function}
void main() {{
    vec3 dir = in_dir;
    int lod = 0;
    {sample}
    v_color = c;
    gl_Position = vec4(float(gl_VertexID % 1024) / 512.0 - 1.0 + 1.0 / 1024.0,
                       float(gl_VertexID / 1024) / 512.0 - 1.0 + 1.0 / 1024.0, 0.0, 1.0);
}}
"""


SAMPLE_FS = """
#version 330
in vec4 v_color;
out vec4 f_color;
void main() { f_color = v_color; }
"""


def gl_sample(faces: np.ndarray, dirs: np.ndarray, seam: str) -> np.ndarray:
    """Upload faces as a GL cube map and sample it with world directions (one point each)."""
    ctx = get_context()
    n = faces.shape[1]
    cube = ctx.texture_cube((n, n), 4, faces.astype("f4").tobytes(), dtype="f4")
    cube.filter = (moderngl.LINEAR, moderngl.LINEAR)
    ctx.enable_direct(0x884F)  # GL_TEXTURE_CUBE_MAP_SEAMLESS
    prog = ctx.program(vertex_shader=sample_vs(seam), fragment_shader=SAMPLE_FS)
    vbo = ctx.buffer(dirs.astype("f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f", "in_dir")])
    target = ctx.texture((1024, 1024), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    fbo.use()
    ctx.viewport = (0, 0, 1024, 1024)
    ctx.clear()
    cube.use(0)
    vao.render(moderngl.POINTS, vertices=len(dirs))
    out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(-1, 4)
    for obj in (fbo, target, vao, vbo, prog, cube):
        obj.release()
    return out[: len(dirs)]


@pytest.mark.parametrize("seam", ["fov", "none"])
def test_gl_cube_lookup_returns_the_scene_in_that_direction(seam: str) -> None:
    """Direction sky: GL's lookup with a world direction gives 0.5*d + 0.5 for that d."""
    n = 64
    req = validate_request(
        {
            "size": n,
            "seam": seam,
            "format": "ktx2",
            "pixel": "rgba16f",
            "scene": {"background": {"type": "direction"}},
        }
    )
    (faces,) = render_levels(req)
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(4000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    got = gl_sample(faces.astype(np.float32), dirs, seam)[:, :3]
    err = np.abs(got - (0.5 * dirs + 0.5)).max()
    # bilinear between texel centres of a smooth function: second-order error only
    assert err < (2e-3 if seam == "fov" else 6e-3), err


def test_gl_cube_lookup_finds_markers() -> None:
    req = validate_request({"size": 32, "format": "ktx2", "scene": markers_scene()})
    (faces,) = render_levels(req)
    axes = np.array([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], float)
    got = gl_sample(faces.astype(np.float32) / 255.0, axes, "fov")
    for face, colour in enumerate(MARKER_COLOURS):
        np.testing.assert_allclose(got[face, :3], colour, atol=1e-3)


def test_srgb_reference() -> None:
    assert srgb8(np.array([0.0, 1.0, 0.5])).tolist() == [0, 255, 188]
