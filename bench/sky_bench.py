"""Issue 19: the physical sky against Mitsuba 3's `sunsky` (tests/reference/sky_compare.py)
and what it costs.

- error: per sun elevation and turbidity, the dome's mean relative error over texels above
  the horizon more than 2 degrees from the sun (N = 16 faces, one texel-centre ray each),
  and the sun's light on a plane facing it against a directional light of Mitsuba's sun
  irradiance;
- cost: render_ms of a probe with the physical sky against the same probe with a
  `gradient` sky (interleaved, best of `repeat`), sky only and in the bench scene
  (renderer.demo, defaults); the physical sky's own sun (a shadowed directional light)
  is off there, so the rows compare the skies alone, and one row adds it.
"""

from __future__ import annotations

import copy
from functools import partial
from typing import Any

from bench.render_bench import interleaved_best
from renderer.demo import bench_scene
from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.reference.sky_compare import ELEVATIONS, TURBIDITIES, dome_error, sun_error

N_ERROR = 16
GRADIENT = {"type": "gradient"}
SKY = {"type": "sky", "sun_elevation": 30.0, "turbidity": 3.0, "sun": False}


def _render_ms(req: dict[str, Any]) -> float:
    return float(render_request(validate_request(req)).render_ms)


def _request(scene: dict[str, Any], background: dict[str, Any], n: int) -> dict[str, Any]:
    scene = copy.deepcopy(scene)
    scene["background"] = background
    return {"size": n, "position": [0.0, 1.5, 0.0], "scene": scene}


def error_rows() -> list[str]:
    lines = [f"{'elevation':>9s} {'turbidity':>9s} {'dome mre':>9s} {'sun':>8s}"]
    for e in ELEVATIONS:
        for t in TURBIDITIES:
            mre, _ = dome_error(e, t, N_ERROR)
            sun = sun_error(e, t, N_ERROR)
            lines.append(f"{e:9.0f} {t:9.1f} {100 * mre:8.3f}% {100 * sun:7.3f}%")
    return lines


def cost_rows(sizes: tuple[int, ...], repeat: int) -> list[str]:
    lines = [f"{'scene':28s} {'N':>5s} {'gradient ms':>11s} {'sky ms':>11s} {'ratio':>6s}"]
    scenes: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
        "sky only": ({"objects": []}, SKY),
        "bench scene": (bench_scene(), SKY),
        "bench scene + the sky's sun": (bench_scene(), {**SKY, "sun": True}),
    }
    for name, (scene, sky_bg) in scenes.items():
        for n in sizes:
            best = interleaved_best(
                {
                    "gradient": partial(_render_ms, _request(scene, GRADIENT, n)),
                    "sky": partial(_render_ms, _request(scene, sky_bg, n)),
                },
                repeat,
            )
            g, p = best["gradient"], best["sky"]
            lines.append(f"{name:28s} {n:5d} {g:11.1f} {p:11.1f} {p / g:6.2f}")
    return lines


def run(quick: bool = False) -> str:
    sizes, repeat = ((64,), 2) if quick else ((256, 1024), 5)
    lines = ["error against Mitsuba 3 sunsky (N = 16):", *error_rows(), ""]
    lines += ["cost (render_ms, best of interleaved runs, caches warm):"]
    lines += cost_rows(sizes, repeat)
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
