"""The three.js peer (issue 20): the shared glTF assets (../shared/gltf) probed at N = 256
by headless three.js in Chromium (GLTFLoader with its Draco, KTX2 and meshopt decoders,
CubeCamera, readRenderTargetPixels of the six faces; WebGL on SwiftShader) and by our
service over HTTP (`cubeprobe serve`, one worker; PNG cross, timed to the last byte), in
turns per asset, in one run.

Ours: `plain` is `sky_light` 0 and no bounce, `defaults` the request with nothing else set;
each probe moves the position by a micrometre so that it misses the result cache (the
worker's uploaded scene stays warm). three.js: `first` parses the file and renders its
first probe, `render` is a warm probe's render and readback. The same probe position (in
front of the model, +Z of its bounds) and file bytes on both sides; three.js lights the
scene with the file's lights and a dim ambient light. Goals: plain <= 1.0x three.js's render,
defaults <= 2x, as geometric means over the assets.
"""

from __future__ import annotations

import math
import mimetypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

from bench.processes import free_port, wait_until
from bench.processes import stop as stop_server
from renderer.scenefile import SceneFile, load_scene_file

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared" / "gltf"
PAGE = Path(__file__).resolve().parent / "three_peer"
ORIGIN = "http://peer.bench"
N = 256
# The WebGL flags the browser tests use (tests/browser/conftest.py): SwiftShader, no GPU.
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
    "--disable-background-networking", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]  # fmt: skip


def assets() -> list[tuple[str, Path]]:
    """(name, file) of each shared asset: its one .glb, else its one .gltf."""
    if not SHARED.is_dir():
        raise SystemExit(f"no {SHARED}: the shared glTF assets are set up with the worktree")
    out = []
    for folder in sorted(p for p in SHARED.iterdir() if p.is_dir()):
        files = sorted(folder.glob("*.glb")) or sorted(folder.glob("*.gltf"))
        if files:
            out.append((folder.name, files[0]))
    return out


def chromium() -> str:
    path = os.environ.get("CUBEPROBE_CHROMIUM", "/usr/bin/chromium")
    if not Path(path).exists():
        raise SystemExit("no Chromium: `make test-deps` installs Debian's chromium")
    return path


def _server(tmp: str) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    env.update(
        CUBEPROBE_PORT=str(port), CUBEPROBE_DATA_DIR=tmp, CUBEPROBE_WORKERS="1",
        CUBEPROBE_LOG_LEVEL="warning",
    )  # fmt: skip
    with open(Path(tmp) / "server.log", "ab") as log:
        proc = subprocess.Popen(
            [str(Path(sys.executable).parent / "cubeprobe"), "serve"], env=env, stdout=log,
            stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    wait_until(f"{url}/readyz")
    return proc, url


def _route(route: Any, files: dict[str, bytes]) -> None:
    path = route.request.url[len(ORIGIN) :].split("?")[0]
    if path.startswith("/files/") and path[7:] in files:
        route.fulfill(status=200, body=files[path[7:]], content_type="application/octet-stream")
        return
    for prefix, root in (("/node_modules/", ROOT / "node_modules"), ("/peer/", PAGE)):
        target = (root / path[len(prefix) :]).resolve()
        if path.startswith(prefix) and target.is_file() and root.resolve() in target.parents:
            kind = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
            if target.suffix in (".js", ".mjs"):
                kind = "text/javascript"
            route.fulfill(status=200, body=target.read_bytes(), content_type=kind)
            return
    route.fulfill(status=404, body="not found")


def _position(answer: dict[str, Any]) -> list[float]:
    lo, hi = answer["bounds"]["min"], answer["bounds"]["max"]
    centre = [(a + b) / 2 for a, b in zip(lo, hi, strict=True)]
    extent = max(b - a for a, b in zip(lo, hi, strict=True))
    return [centre[0], centre[1], hi[2] + 0.75 * extent]


def _ours(
    http: httpx.Client, scene_id: str, pos: list[float], plain: bool, i: int, size: int
) -> float:
    scene: dict[str, Any] = {"gltf": scene_id}
    if plain:
        scene.update(sky_light=0.0, bounces=0)
    body = {"size": size, "position": [pos[0] + 1e-6 * (i + 1), pos[1], pos[2]], "scene": scene}
    t = time.perf_counter()
    r = http.post("/cubemap", json=body)
    r.read()
    took = (time.perf_counter() - t) * 1e3
    assert r.status_code == 200, r.text
    return took


def _geomean(xs: list[float]) -> float:
    return math.exp(sum(math.log(x) for x in xs) / len(xs))


def run(quick: bool = False, names: list[str] | None = None, size: int = N) -> str:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="cubeprobe-three-") as tmp:
        proc, url = _server(tmp)
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
                try:
                    return table(browser, url, quick, names, size)
                finally:
                    browser.close()
        finally:
            stop_server(proc)


def table(
    browser: Any, url: str, quick: bool = False, names: list[str] | None = None, size: int = N
) -> str:
    """The bench's table, from a launched Chromium and a running `cubeprobe serve` at url
    (the browser tests pass their shared ones)."""
    if not (ROOT / "node_modules" / "three").is_dir():
        raise SystemExit("no node_modules/three: run `make test-deps` (npm install)")
    repeats = 2 if quick else 4
    chosen = [(n, p) for n, p in assets() if names is None or n in names]
    files: dict[str, SceneFile] = {name: load_scene_file(path) for name, path in chosen}
    rows = [
        f"N = {size}, ms, best of {repeats} in turns; ours over HTTP (PNG cross, to the last "
        "byte), three.js in Chromium (SwiftShader)",
        "| asset | three.js first (parse + probe) | three.js render + readback | ours plain "
        "| ours defaults | plain / three.js | defaults / three.js |",
        "|---|---|---|---|---|---|---|",
    ]
    ratios: dict[str, list[float]] = {"plain": [], "defaults": []}
    with httpx.Client(base_url=url, timeout=600) as http:
        page = browser.new_page()
        try:
            page.route(f"{ORIGIN}/**", lambda r: _route(r, {k: f.data for k, f in files.items()}))
            page.goto(f"{ORIGIN}/peer/index.html")
            page.wait_for_selector("body[data-ready=true]", state="attached")
            for name, sf in files.items():
                up = http.post("/scenes", content=sf.data, headers={"Content-Type": sf.media_type})
                assert up.status_code in (200, 201), up.text
                scene_id, pos = up.json()["id"], _position(up.json())
                first = page.evaluate("([a, n, p]) => loadScene(a, n, p)", [name, size, pos])
                _ours(http, scene_id, pos, True, -1, size)  # the worker imports it
                t: dict[str, list[float]] = {"three": [], "plain": [], "defaults": []}
                for i in range(repeats):
                    t["three"].append(
                        page.evaluate("([a, n, p]) => probeScene(a, n, p)", [name, size, pos])
                    )
                    t["plain"].append(_ours(http, scene_id, pos, True, 2 * i, size))
                    t["defaults"].append(_ours(http, scene_id, pos, False, 2 * i + 1, size))
                three, plain, dflt = (min(t[k]) for k in ("three", "plain", "defaults"))
                ratios["plain"].append(plain / three)
                ratios["defaults"].append(dflt / three)
                rows.append(
                    f"| {name} | {first:.0f} | {three:.1f} | {plain:.1f} | {dflt:.1f} "
                    f"| {plain / three:.2f} | {dflt / three:.2f} |"
                )
        finally:
            page.close()
    rows.append(
        f"\ngeometric mean over {len(files)} assets: plain / three.js "
        f"{_geomean(ratios['plain']):.2f} (goal <= 1.0), defaults / three.js "
        f"{_geomean(ratios['defaults']):.2f} (goal <= 2)"
    )
    return "\n".join(rows)


if __name__ == "__main__":
    print(run())
