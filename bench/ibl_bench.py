"""Issue 11: what the IBL filters cost against the render they start from, and their error
against quadrature as a function of the sample count.

Table 1 (bench scene): `render` is the plain probe (rgba16f, seam fov, one level); `source`
the seam-"none" radiance cube that lambertian maps (and rgba8 or other-size ggx chains)
render to sample; `ggx` the prefilter of levels 1.. on the GPU; `ggx req` the whole
request (level 0, the prefilter of it, encode);
`lamb 32` a 32-texel irradiance map from the same source; `sh` the numpy projection;
`chain/render` what the request costs beyond its level-0 render (an rgba16f power-of-two
chain filters that render itself: no separate source).
Table 2 (direction sky, N = 256): worst |level - (0.5 + 0.5 k(alpha) R)| over all levels,
k by quadrature, with the default per-level sample counts scaled; then the same for the
irradiance map (0.5 + n/3) by sample count.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from bench.render_bench import best_ms
from renderer.conventions import face_directions, level_sizes
from renderer.demo import bench_scene
from renderer.ibl import GGX_SAMPLES, RadianceCube, irradiance, prefilter_ggx, sh9
from renderer.ibl.prefilter import ggx_sample_counts, level_roughness
from renderer.ibl.probe import radiance_faces
from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request
from tests.ibl.quadrature import k_linear


def cost_table(sizes: tuple[int, ...], repeat: int) -> list[str]:
    r = get_renderer()
    lines = [
        "    N   render  source     ggx  lamb 32     sh  ggx req  ggx/render  ggx req/render"
        "  chain/render",
    ]
    for n in sizes:
        req = validate_request(
            {"size": n, "format": "ktx2", "pixel": "rgba16f", "position": [0, 1.5, 0],
             "scene": bench_scene()}
        )  # fmt: skip
        render = best_ms(partial(r.render, req), repeat)
        source = best_ms(partial(radiance_faces, r, req, n), repeat)
        faces = radiance_faces(r, req, n)
        cube = RadianceCube(r.ctx, faces)
        try:
            ggx = best_ms(partial(prefilter_ggx, cube, n, "fov"), repeat)
            lamb = best_ms(partial(irradiance, cube, 32, "fov"), repeat)
        finally:
            cube.release()
        sh = best_ms(partial(sh9, faces), repeat)
        full_req = validate_request({**req.model_dump(mode="json"), "filter": "ggx"})
        full = best_ms(partial(render_request, full_req), repeat)
        lines.append(
            f"{n:5d} {render:8.1f} {source:7.1f} {ggx:7.1f} {lamb:8.1f} {sh:6.1f} {full:8.1f}"
            f" {ggx / render:11.2f} {full / render:15.2f} {(full - render) / render:13.2f}"
        )
    return lines


def _linear_error(levels: list[np.ndarray], n: int) -> float:
    sizes = level_sizes(n, True)
    worst = 0.0
    for level, (size, rough) in enumerate(zip(sizes, level_roughness(len(sizes)), strict=True)):
        if level == 0:
            continue
        d = face_directions(size, "fov" if size > 1 else "none")
        want = 0.5 + 0.5 * k_linear(rough**2) * d
        if size == 1:
            want = want.mean(axis=0, keepdims=True)
        worst = max(worst, float(np.abs(levels[level - 1][..., :3] - want).max()))
    return worst


def error_table(n: int, repeat: int) -> list[str]:
    r = get_renderer()
    req = validate_request({"size": n, "scene": {"background": {"type": "direction"}}})
    cube = RadianceCube(r.ctx, radiance_faces(r, req, n))
    lines = [f"direction sky, N = {n}: ggx chain (worst over levels 1..), counts per level"]
    try:
        for scale in (0.25, 0.5, 1.0, 2.0):
            counts = tuple(max(1, int(c * scale)) for c in GGX_SAMPLES)
            ms = best_ms(partial(prefilter_ggx, cube, n, "fov", counts), repeat)
            err = _linear_error(prefilter_ggx(cube, n, "fov", counts), n)
            shown = ggx_sample_counts(len(level_sizes(n, True)), counts)[1:5]
            lines.append(f"  samples {str(shown):22s} {ms:8.1f} ms   worst error {err:.4f}")
        lines.append("irradiance map, 32 texels (worst |E/pi - (0.5 + n/3)|)")
        want = 0.5 + face_directions(32, "fov") / 3
        for count in (64, 128, 256, 512, 1024):
            ms = best_ms(partial(irradiance, cube, 32, "fov", count), repeat)
            err = float(np.abs(irradiance(cube, 32, "fov", count)[..., :3] - want).max())
            lines.append(f"  samples {count:5d} {' ' * 14} {ms:8.1f} ms   worst error {err:.4f}")
    finally:
        cube.release()
    return lines


def run(quick: bool = False, sizes: tuple[int, ...] | None = None) -> str:
    sizes = sizes or ((64, 128) if quick else (128, 256, 512))
    repeat = 1 if quick else 3
    lines = ["ms, best of runs (what each column is: docs/bench.md, Image-based lighting)"]
    lines += cost_table(sizes, repeat)
    lines += [""] + error_table(64 if quick else 256, repeat)
    return "\n".join(lines)
