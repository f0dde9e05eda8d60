"""What the defaults (`bounces: 1, sky_light: 1`) cost cold against a plain probe
(`bounces: 0, sky_light: 0`) on the reference's Cornell box and spheres scenes: N = 64,
the environment chain and its shadow maps built afresh each time, interleaved, medians.

    .venv/bin/python -m bench.volume_cost [runs]
"""

from __future__ import annotations

import statistics
import sys
import time

from renderer.render.face_render import get_renderer
from renderer.validate import validate_request
from tests.reference.scenes import cornell, spheres_on_plane

N = 64


def main(runs: int = 9) -> None:
    renderer = get_renderer()
    for name, sc in (("cornell", cornell()), ("spheres", spheres_on_plane())):
        reqs = {
            "plain": validate_request(sc.request(N)),
            "defaults": validate_request(sc.request(N, bounces=1, sky_light=1.0)),
        }
        ms: dict[str, list[float]] = {k: [] for k in reqs}
        for i in range(runs + 1):
            for k, req in reqs.items():
                renderer.environments.items.clear()
                renderer.shadow_maps.clear()
                t = time.perf_counter()
                renderer.render(req)
                if i:  # the first turn warms programs up
                    ms[k].append((time.perf_counter() - t) * 1e3)
        plain, full = (statistics.median(ms[k]) for k in ("plain", "defaults"))
        ratio = full / plain
        print(f"{name:8s} plain {plain:7.1f} ms  defaults cold {full:7.1f} ms  {ratio:5.2f}x")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 9)
