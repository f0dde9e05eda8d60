"""Print the leak figures of docs/lighting.md ("Shadow bias"): per scene and light, the
largest excess over the probe with no lights (linear) and the count of texels more than
1/255 above it, over the texels the numpy reference finds out of the light's reach.

    python -m tests.lighting.leak_figures [sizes, e.g. 16,32,64] [face size] [bounces]
"""

from __future__ import annotations

import sys

from tests.lighting import leak_scenes as ls


def main(argv: list[str]) -> None:
    sizes = [int(s) for s in argv[0].split(",")] if argv else [16, 17, 32, 64, 128, 1024]
    n = int(argv[1]) if len(argv) > 1 else 48
    bounces = int(argv[2]) if len(argv) > 2 else 0
    print(f"probe faces {n}, bounces {bounces}; per map size: max excess / texels > 1/255")
    scenes = [ls.room(), ls.box_room(), ls.thick_room(), ls.partition(), ls.corridor()]
    for sc in scenes:
        dark = [ls.linear(sc.request(None, eye, n, 16, bounces)) for eye in sc.eyes]
        for light in ls.lights_for(sc):
            judged = [ls.reference_dark(sc, light, eye, n) for eye in sc.eyes]
            cells = []
            for size in sizes:
                top, count = 0.0, 0
                for k, eye in enumerate(sc.eyes):
                    lit = ls.linear(sc.request(light, eye, n, size, bounces))
                    m, c = ls.excess(lit, dark[k], judged[k])
                    top, count = max(top, m), count + c
                cells.append(f"{size}: {top:.3f}/{count}")
            kind = light["type"]
            if kind == "directional":
                kind = "sun " + ",".join(f"{v:g}" for v in light["direction"])
            print(f"{sc.name:11s} {kind:22s} " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
