"""Issue 19: the service's lighting against Mitsuba 3 (tests/reference), per scene and light
path: mean relative error over the texels that see geometry (lit, off edges), the edge
texels (within one texel of a silhouette, crease or shadow edge) separately, the largest
value where the reference is in shadow (and how many such texels exceed 1/255), the
reference's noise, and what each render cost (ours: render_ms of the probe, its environment
chain built cold; Mitsuba: seconds, scalar_rgb on one core).

- direct: `bounces: 0, sky_light: 0` against the noise-free reference (a ray per texel
  centre, delta lights evaluated with shadow rays); at face sizes 16, 24, 32, and the closed
  room under three suns outside (dark throughout: only the leak columns count) at 32 and 64.
- sky: `bounces: 0, sky_light: 1` against the direct reference plus Mitsuba's `path` at
  depth 2 with the sky alone (scenes with a sky); `term` is the sky light alone.
- bounce: the defaults (`bounces: 1`) against `path` at depth 3 (direct light plus one
  indirect bounce), and each surface's bounce light in total, ours over Mitsuba's.

Path-traced rows leave spot lights out (the corridor's; Mitsuba's spot has another falloff)
and trace a subset of texels (TEXELS off edges, a quarter of that on edges)
with two independent seeds: noise is the mean over texels of |a - b| / 2 over (a + b) / 2,
the relative standard error of the reference they average.
"""

from __future__ import annotations

import numpy as np

from tests.reference.compare import Errors, errors, noise, per_object, service, subset
from tests.reference.render import Direct, direct, path
from tests.reference.scenes import DARK, THICK, THIN, Scene

N_PATH = 16
TEXELS = 256
SPP = 256  # per seed
HEADER = (
    f"{'scene':23s} {'path':6s} {'N':>3s} {'mre':>8s} {'edge':>8s} {'texels':>6s} "
    f"{'edges':>5s} {'dark max':>8s} {'leaks':>6s} {'noise':>7s} {'ours ms':>8s} "
    f"{'mitsuba s':>9s}"
)


def _row(name: str, kind: str, n: int, e: Errors, nz: float | None, ms: float, s: float) -> str:
    noise_cell = "exact" if nz is None else f"{100 * nz:6.2f}%"
    return f"{name:23s} {kind:6s} {n:3d} {e.row()} {noise_cell:>7s} {ms:8.1f} {s:9.1f}"


def direct_rows(sizes: tuple[int, ...], scenes: dict[str, Scene]) -> list[str]:
    out = []
    for n in sizes:
        for name, sc in scenes.items():
            req = sc.request(n)
            ref = direct(req, n)
            ours, ms = service(req)
            e = errors(ours, ref.rgb, ref.hit, ref.edge)
            out.append(_row(name, "direct", n, e, None, ms, ref.seconds))
    return out


def _texels(ref: Direct, count: int) -> np.ndarray:
    return subset(ref.hit & ~ref.edge, count) | subset(ref.hit & ref.edge, count // 4)


def path_rows(
    name: str, sc: Scene, texels: int, spp: int, n: int = N_PATH
) -> tuple[list[str], str]:
    sc = sc.traceable()
    ref = direct(sc.request(n), n)
    tex = _texels(ref, texels)
    ours_direct, _ = service(sc.request(n))
    out: list[str] = []
    sky = np.zeros_like(ref.rgb)  # the reference's sky light: none without a sky
    if any(sc.background):
        req = sc.request(n, sky_light=1.0)
        ours, ms = service(req)
        a, t1 = path(req, n, spp, 1, 2, lights=False, texels=tex)
        b, t2 = path(req, n, spp, 2, 2, lights=False, texels=tex)
        sky = (a + b) / 2
        e = errors(ours, ref.rgb + sky, ref.hit, ref.edge)
        term = errors(ours - ours_direct, sky, ref.hit, ref.edge)
        out.append(_row(name, "sky", n, e, noise(a, b, ref.hit & ~ref.edge), ms, t1 + t2))
        out.append(
            f"{'':23s} {'term':6s} {'':3s} {100 * term.mre:7.2f}% {100 * term.mre_edge:7.2f}%"
            "   (the sky light alone, ours with it minus without)"
        )
    req = sc.request(n, bounces=1, sky_light=1.0)
    ours, ms = service(req)
    a, t1 = path(req, n, spp, 3, 3, texels=tex)
    b, t2 = path(req, n, spp, 4, 3, texels=tex)
    traced = (a + b) / 2
    e = errors(ours, traced, ref.hit, ref.edge)
    out.append(_row(name, "bounce", n, e, noise(a, b, ref.hit & ~ref.edge), ms, t1 + t2))
    # each surface's bounce light: ours (defaults minus bounces 0 with the sky) over Mitsuba's
    # (depth 3 minus the direct reference and its depth-2 sky)
    ours_b0, _ = service(sc.request(n, sky_light=1.0))
    mask = np.isfinite(traced)
    ob = per_object(np.where(mask, ours - ours_b0, np.nan), ref.obj, sc.names)
    rb = per_object(traced - ref.rgb - sky, ref.obj, sc.names)
    cells = [f"{k} {ob[k] / v:.2f}x" for k, v in rb.items() if v > 1e-3 * max(rb.values())]
    ratios = f"{name}: " + ", ".join(cells)
    return out, ratios


def run(quick: bool = False, sizes: tuple[int, ...] = (16, 24, 32)) -> str:
    scenes = {k: f() for k, f in {**THICK, **THIN}.items()}
    service(scenes["cornell"].request(8))  # the GL context and programs: not the first row's
    lines = [HEADER, "-" * len(HEADER)]
    lines += direct_rows(sizes[:1] if quick else sizes, scenes)
    dark = {k: f() for k, f in DARK.items()}  # leaks are a texel wide: finer faces show more
    lines += direct_rows((32,) if quick else (32, 64), dark)
    texels, spp = (32, 32) if quick else (TEXELS, SPP)
    ratios = []
    for name, sc in scenes.items():
        if quick and name not in ("cornell", "spheres"):
            continue
        rows, r = path_rows(name, sc, texels, spp)
        lines += rows
        ratios.append(r)
    lines.append(
        f"path rows: N = {N_PATH}, {texels} texels off edges and {texels // 4} on edges, "
        f"2 x {spp} spp; mre/edge over lit texels; dark max: ours where Mitsuba is 0"
    )
    lines.append("bounce light per surface, ours / Mitsuba (target: within 1.3x):")
    lines += ["  " + r for r in ratios]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
