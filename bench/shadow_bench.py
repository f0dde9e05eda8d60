"""Issue 10 speed tables: what shadows cost. The bench scene (renderer.demo) with 1, 4 and
16 lights of one kind, rendered with and without shadows in turns on the same context; the
ratio is shadowed / unshadowed time of the whole probe render (faces drawn, read back),
the maps drawn for each render (the renderer's kept maps emptied first).
And what sky light and each bounce cost (`sky_rows`): the bench scene with its own lights
and `sky_light` 1 at `bounces` 0..3 against the same probe with `sky_light` 0, cold (the
renderer's environment cache emptied before each render, so the chain is built: what a
first request pays; the kept shadow maps emptied too) and warm (the chain cached: the
environment term alone).

Goal on llvmpipe: one shadowed directional light at most 1.5x the unshadowed probe at
N = 256."""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import partial
from typing import Any

from bench.render_bench import interleaved_best, timed
from renderer.demo import bench_scene
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request

GOAL = 1.5


def _lights(kind: str, count: int, shadows: bool) -> list[dict[str, Any]]:
    out = []
    for i in range(count):
        a = 2 * math.pi * i / count
        if kind == "directional":
            light = {"direction": [math.cos(a), -1.5, math.sin(a)], "intensity": 3.0 / count}
        else:
            light = {"position": [4 * math.cos(a), 3.0, 4 * math.sin(a) - 2], "intensity": 20.0}
        out.append({"type": kind, **light, "shadows": shadows})
    return out


def _request(n: int, kind: str, count: int, shadows: bool) -> Any:
    scene = {**bench_scene(), "lights": _lights(kind, count, shadows)}
    return validate_request({"size": n, "position": [0, 1.5, 0], "scene": scene})


def rows(
    sizes: tuple[int, ...], counts: tuple[int, ...], kinds: tuple[str, ...], repeat: int
) -> Iterator[tuple[str, int, int, float, float]]:
    renderer = get_renderer()

    def drawn(req: Any) -> None:
        renderer.shadow_maps.clear()  # the maps are drawn, not the kept ones reused
        renderer.render(req)

    for kind in kinds:
        for n in sizes:
            for count in counts:
                on, off = _request(n, kind, count, True), _request(n, kind, count, False)
                # The goal's row is cheap and the machine noisy: three times the repeats.
                goal = (kind, n, count) == ("directional", 256, 1)
                best = interleaved_best(
                    {
                        "on": timed(partial(drawn, on)),
                        "off": timed(partial(renderer.render, off)),
                    },
                    3 * repeat if goal else repeat,
                )
                yield kind, n, count, best["off"], best["on"]


def _sky_request(n: int, sky_light: float, bounces: int) -> Any:
    scene = {**bench_scene(), "sky_light": sky_light, "bounces": bounces}
    return validate_request({"size": n, "position": [0, 1.5, 0], "scene": scene})


def sky_rows(n: int, repeat: int) -> Iterator[tuple[str, float, float, float]]:
    """(label, ms without sky light, cold ms, warm ms) per bounce count."""
    renderer = get_renderer()
    cache = renderer.environments.items

    def cold(req: Any) -> None:
        cache.clear()  # every environment of the chain is built again
        renderer.shadow_maps.clear()  # with its bounce probes' shadow maps
        renderer.render(req)

    off = timed(partial(renderer.render, _sky_request(n, 0.0, 1)))
    for bounces in range(4):
        req = _sky_request(n, 1.0, bounces)
        fns = {"off": off, "cold": timed(partial(cold, req))}
        fns["warm"] = timed(partial(renderer.render, req))
        best = interleaved_best(fns, repeat)
        yield f"bounces {bounces}", best["off"], best["cold"], best["warm"]


def sky_table(n: int, repeat: int) -> list[str]:
    lines = [
        "sky light     N  no sky light ms  cold ms  ratio  warm ms  ratio",
        "----------  ----  ---------------  -------  -----  -------  -----",
    ]
    for label, off, cold, warm in sky_rows(n, repeat):
        lines.append(
            f"{label:<10}  {n:>4}  {off:>15.1f}  {cold:>7.1f}  {cold / off:>5.2f}"
            f"  {warm:>7.1f}  {warm / off:>5.2f}"
        )
    lines.append(
        "cold: the environment chain built (sky mask, then one probe per bounce); "
        "warm: it is cached"
    )
    return lines


def run(quick: bool = False, sizes: tuple[int, ...] = (256, 1024), sky_size: int = 256) -> str:
    repeat = 2 if quick else 5
    kinds = ("directional",) if quick else ("directional", "point")
    counts = (1, 4) if quick else (1, 4, 16)
    lines = [
        "light        N  lights  no shadows ms  shadows ms  ratio",
        "-----------  ----  ------  -------------  ----------  -----",
    ]
    goal = None
    for kind, n, count, off, on in rows(sizes, counts, kinds, repeat):
        lines.append(f"{kind:<11}  {n:>4}  {count:>6}  {off:>13.1f}  {on:>10.1f}  {on / off:>5.2f}")
        if (kind, n, count) == ("directional", 256, 1):
            goal = on / off
    if goal is not None:
        met = "met" if goal <= GOAL else "NOT met"
        lines.append(f"goal: 1 shadowed directional light at N=256 <= {GOAL}x: {goal:.2f}x ({met})")
    lines.append("shadow maps 1024^2 (scene.shadow_map_size default); a point light is 6 tiles")
    return "\n".join([*lines, "", *sky_table(sky_size, repeat)])


if __name__ == "__main__":
    print(run())
