"""Issue 20 speed table: the defaults (shadows, sky light, one bounce) against the plain
probe (`sky_light: 0`, every light's shadows off), on the same renderer, interleaved.

- lit scene: the bench scene (renderer.demo: 35 objects, a sun and a point light, both
  shadowed by default) at N = 256 and 1024;
  - first probe: nothing kept (the renderer's environments and shadow maps emptied before
    each render): what a scene's first probe pays;
  - second probe: another position of a scene whose first probe was rendered: the shadow
    maps (the probe's and the bounce probe's) are kept, the environment chain is the new
    position's own;
  - grid: 8 probes of a batch grid in one go, from empty caches, per probe;
- all-unlit glTF: DamagedHelmet with its material made KHR_materials_unlit, with the
  bench scene's lights: the defaults build no chain and no shadow map (the bytes are
  identical), so they should cost what the plain probe does.

Goals: defaults <= 2x plain on the lit scene; <= 1.1x on the unlit glTF.
"""

from __future__ import annotations

import copy
import json
import struct
import sys
from collections.abc import Callable
from functools import partial
from typing import Any

from bench.gltf_bench import HELMET
from bench.render_bench import interleaved_best, timed
from renderer.demo import bench_scene
from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request

A, B = [0.0, 1.5, 0.0], [3.0, 1.0, -1.5]
GRID = [[x, 1.0 + 0.5 * (i % 2), z] for i, (x, z) in enumerate(
    [(-3.0, -1.0), (-1.0, -1.0), (1.0, -1.0), (3.0, -1.0),
     (-3.0, 1.5), (-1.0, 1.5), (1.0, 1.5), (3.0, 1.5)])]  # fmt: skip


def plain(scene: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(scene)
    out["sky_light"] = 0.0
    for light in out.get("lights", []):
        light["shadows"] = False
    if isinstance(out.get("gltf"), dict):
        out["gltf"]["shadows"] = False
    return out


def _req(n: int, position: list[float], scene: dict[str, Any]) -> Any:
    return validate_request({"size": n, "position": position, "scene": scene})


def _empty() -> None:
    r = get_renderer()
    r.environments.clear()
    r.shadow_maps.clear()


class _Bytes:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def read(self, scene_id: str) -> bytes:
        return self.data


def unlit_helmet() -> bytes:
    """DamagedHelmet's GLB with every material KHR_materials_unlit."""
    data = (HELMET / "DamagedHelmet.glb").read_bytes()
    (json_len,) = struct.unpack("<I", data[12:16])
    doc = json.loads(data[20 : 20 + json_len])
    rest = data[20 + json_len :]
    for m in doc.get("materials", []):
        m.setdefault("extensions", {})["KHR_materials_unlit"] = {}
    doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_materials_unlit"})
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def lit_rows(n: int, repeat: int) -> list[tuple[str, float, float]]:
    """(label, plain ms, defaults ms) per row of the lit scene."""
    r = get_renderer()
    scene = bench_scene()
    flat = plain(scene)

    def first(sc: dict[str, Any]) -> Callable[[], float]:
        req = _req(n, A, sc)

        def run() -> float:
            _empty()
            return timed(lambda: r.render(req))()

        return run

    def second(sc: dict[str, Any]) -> Callable[[], float]:
        a, b = _req(n, A, sc), _req(n, B, sc)

        def run() -> float:
            _empty()
            r.render(a)  # the scene's first probe, untimed
            return timed(lambda: r.render(b))()

        return run

    def grid(sc: dict[str, Any]) -> Callable[[], float]:
        reqs = [_req(n, p, sc) for p in GRID]

        def run() -> float:
            _empty()
            return timed(lambda: [r.render(q) for q in reqs])() / len(reqs)

        return run

    out = []
    for label, make in (("first probe", first), ("second probe", second), ("grid of 8", grid)):
        best = interleaved_best({"plain": make(flat), "defaults": make(scene)}, repeat)
        out.append((label, best["plain"], best["defaults"]))
    return out


def unlit_row(n: int, repeat: int) -> tuple[str, float, float] | None:
    if not HELMET.is_dir():
        return None
    source = _Bytes(unlit_helmet())
    scene = {
        "gltf": "e" * 64,
        "lights": bench_scene()["lights"],
        "background": {"type": "gradient"},
    }
    reqs = {
        k: _req(n, [0.0, 0.0, 3.0], sc) for k, sc in (("plain", plain(scene)), ("defaults", scene))
    }
    if render_request(reqs["plain"], source).data != render_request(reqs["defaults"], source).data:
        raise AssertionError("the unlit glTF's defaults and plain bytes differ")
    fns = {k: timed(partial(render_request, q, source)) for k, q in reqs.items()}
    best = interleaved_best(fns, repeat)
    return "unlit glTF", best["plain"], best["defaults"]


def run(
    quick: bool = False, sizes: tuple[int, ...] = (256, 1024), repeat: int | None = None
) -> str:
    repeat = repeat or (2 if quick else 5)
    lines = [
        "scene          probe             N  plain ms  defaults ms  ratio  goal",
        "-------------  -------------  ----  --------  -----------  -----  -----",
    ]
    for n in sizes:
        for label, off, on in lit_rows(n, repeat):
            lines.append(
                f"{'bench scene':<13}  {label:<13}  {n:>4}  {off:>8.1f}  {on:>11.1f}"
                f"  {on / off:>5.2f}  <= 2"
            )
        row = unlit_row(n, repeat)
        if row is None:
            lines.append(f"(no ../shared/gltf/DamagedHelmet: the unlit row at N={n} skipped)")
        else:
            label, off, on = row
            lines.append(
                f"{'DamagedHelmet':<13}  {label:<13}  {n:>4}  {off:>8.1f}  {on:>11.1f}"
                f"  {on / off:>5.2f}  <= 1.1"
            )
    lines.append(
        "plain: sky_light 0 and every light's shadows off; defaults: shadows, sky light, "
        "bounces 1; grid: ms per probe"
    )
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
