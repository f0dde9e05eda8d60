"""One GL context per process, and no GPU objects or memory left behind by renders."""

from __future__ import annotations

import gc
import resource

from renderer.render.face_render import get_renderer
from renderer.render.gl_context import get_context
from renderer.validate import validate_request
from tests.scenes import markers_scene


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def test_context_is_reused() -> None:
    assert get_context() is get_context()
    assert get_renderer().ctx is get_context()


def test_no_leak_over_thousands_of_renders() -> None:
    renderer = get_renderer()
    reqs = [
        validate_request(
            {"size": 8, "samples": s, "format": "ktx2", "mipmaps": m, "scene": markers_scene()}
        )
        for s in (1, 4)
        for m in (False, True)
    ]
    for req in reqs * 25:  # warm-up: allocator pools, shader caches
        renderer.render(req)
    gc.collect()
    before = rss_mib()
    for req in reqs * 250:  # 1,000 renders: a leak of 10 KiB a render shows
        renderer.render(req)
    gc.collect()
    grown = rss_mib() - before
    print(f"RSS grew {grown:.1f} MiB")
    assert grown < 10, f"RSS grew {grown:.1f} MiB over 1,000 renders"
