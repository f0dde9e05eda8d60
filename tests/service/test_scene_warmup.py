"""An upload warms the workers (README, "Workers"): after POST /scenes each local worker imports
the scene while idle, so the first probe imports nothing on the render path. Counted by the
workers themselves (`cubeprobe_scene_render_imports_total`, `cubeprobe_scene_warmups_total`),
not timed."""

from __future__ import annotations

import asyncio
import hashlib
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.scenes.source import StoreSceneSource
from app.workers import ProcessPool
from app.workers.warmup import PENDING, Warmups
from app.workers.worker import WorkerOptions
from renderer.request import RenderRequest
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.hooks import hooks_in_environ
from tests.service.conftest import AsgiClient, asgi_app, metric_value
from tests.waiting import wait_until, wait_until_async

GLB = {"Content-Type": "model/gltf-binary"}


def _scene(seed: int) -> bytes:
    """A textured quad (64² noise, so every seed is a different file)."""
    b = GltfBuilder()
    rgba = np.random.default_rng(seed).integers(0, 256, (64, 64, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    mat = b.add_material(base_color_texture=b.tex(b.add_texture(b.add_image(rgba))))
    pos, uv, idx = quad_arrays(2.0, 2.0)
    b.add_node(mesh=b.add_mesh([b.primitive(pos, indices=idx, uv0=uv, material=mat)]))
    return b.glb()


def _probe(scene_id: str) -> dict[str, Any]:
    return {"size": 8, "position": [0.0, 0.0, 2.0], "scene": {"gltf": scene_id}}


def _metric(http: AsgiClient, name: str, **labels: str) -> float:
    return metric_value(http.get("/metrics").text, name, **labels)


def _wait_for_warmups(http: AsgiClient, n: int, outcome: str = "imported") -> None:
    wait_until(
        lambda: _metric(http, "cubeprobe_scene_warmups_total", outcome=outcome) >= n,
        what=f"{n} warm-ups {outcome}",
    )


def test_after_an_upload_the_first_probe_imports_nothing(tmp_path: Path) -> None:
    with asgi_app(tmp_path, workers=1) as (_, http):
        answer = http.post("/scenes", content=_scene(1), headers=GLB)
        assert answer.status_code == 201, answer.text
        _wait_for_warmups(http, 1)  # a client that looks at the answer before it renders
        probe = http.post("/cubemap", json=_probe(answer.json()["id"]))
        assert probe.status_code == 200, probe.text
        assert _metric(http, "cubeprobe_scene_render_imports_total") == 0
        assert _metric(http, "cubeprobe_scene_affinity_total") == 1
        # The same bytes again (200): the worker holds them, nothing is imported.
        again = http.post("/scenes", content=_scene(1), headers=GLB)
        assert again.status_code == 200
        _wait_for_warmups(http, 1, "hit")
        assert _metric(http, "cubeprobe_scene_warmups_total", outcome="imported") == 1


def test_without_the_warm_up_the_first_probe_imports_its_scene(tmp_path: Path) -> None:
    """The counter the test above reads does count cold imports (and the setting works)."""
    with asgi_app(tmp_path, workers=1, scene_warmup=False) as (_, http):
        answer = http.post("/scenes", content=_scene(2), headers=GLB)
        assert answer.status_code == 201, answer.text
        time.sleep(0.5)  # time enough for a warm-up, were one sent
        probe = http.post("/cubemap", json=_probe(answer.json()["id"]))
        assert probe.status_code == 200, probe.text
        assert _metric(http, "cubeprobe_scene_render_imports_total") == 1
        assert _metric(http, "cubeprobe_scene_warmups_total") == 0


def test_a_failing_warm_up_never_fails_the_upload(tmp_path: Path) -> None:
    def broken(scene_id: str) -> None:
        raise RuntimeError("no warm-up today")

    with asgi_app(tmp_path, workers=1) as (app, http):
        app.state.scenes.on_upload = broken
        answer = http.post("/scenes", content=_scene(6), headers=GLB)
        assert answer.status_code == 201, answer.text
        assert http.post("/scenes", content=_scene(6), headers=GLB).status_code == 200
        probe = http.post("/cubemap", json=_probe(answer.json()["id"]))
        assert probe.status_code == 200, probe.text


def _pool(tmp: Path, cache_bytes: int, workers: int = 1) -> ProcessPool:
    options = WorkerOptions(scene_source=StoreSceneSource(tmp), scene_cache_bytes=cache_bytes)
    return ProcessPool(
        workers=workers,
        queue_size=8,
        batch_queue_size=8,
        deadline_s=60,
        recycle_after=1000,
        retry_after_s=1,
        options=options,
    )


def _store(root: Path, data: bytes) -> str:
    scene_id = hashlib.sha256(data).hexdigest()
    path = root / "objects" / scene_id[:2] / scene_id
    path.parent.mkdir(parents=True)
    path.write_bytes(data)
    return scene_id


async def _started(pool: ProcessPool, workers: int) -> None:
    await pool.start()
    await wait_until_async(lambda: pool.queue.idle_slots() >= workers, what="idle workers")


async def _counted(pool: ProcessPool, name: str, n: int) -> None:
    await wait_until_async(lambda: pool.stats().get(name, 0) >= n, what=f"{n} {name}")


def test_one_idle_worker_warms_and_a_scene_past_the_budget_is_not_kept(tmp_path: Path) -> None:
    small, big = _store(tmp_path, _scene(3)), _store(tmp_path, _scene(4))
    pool = _pool(tmp_path, 256 << 20, workers=2)

    def req(scene_id: str) -> RenderRequest:
        return RenderRequest.model_validate(_probe(scene_id))

    async def go() -> None:
        await _started(pool, 2)
        try:
            pool.warm_scene(small)
            await _counted(pool, "warmup_imported", 1)
            await pool.render(req(small))  # sent to the worker that warmed it
            stats = pool.stats()
            assert stats.get("scene_imports_render", 0) == 0
            assert stats["scene_affinity_hits"] == 1
            pool.warm_scene(small)  # uploaded again: a worker holds it, nothing is sent
            assert pool.stats()["warmup_hit"] == 1
            assert pool.stats()["warmup_imported"] == 1  # one worker, not both
        finally:
            await pool.stop()
        # A budget smaller than the scene (64² RGBA with mipmaps is over 16 KiB): the warm-up
        # imports it and lets it go again, so the render imports it as before.
        tight = _pool(tmp_path, 4096)
        await _started(tight, 1)
        try:
            tight.warm_scene(big)
            await _counted(tight, "warmup_too_big", 1)
            await tight.render(req(big))
            assert tight.stats()["scene_imports_render"] == 1
            assert tight.stats().get("warmup_imported", 0) == 0
        finally:
            await tight.stop()
        # No budget: nothing is sent at all.
        off = _pool(tmp_path, 0)
        off.warm_scene(small)
        assert not off.warmups and off.stats().get("warmup_dropped", 0) == 0

    asyncio.run(go())


def test_a_render_that_waits_goes_before_a_warm_up(tmp_path: Path) -> None:
    """The warm-up of S is queued while the only worker renders, and a render of S right
    after it: the render goes first (it imports S: a cold miss), the warm-up then finds S."""
    scene = _store(tmp_path, _scene(5))
    pool = _pool(tmp_path, 256 << 20)

    async def go() -> None:
        await _started(pool, 1)
        try:
            slow = asyncio.ensure_future(pool.render(RenderRequest(size=16)))
            await wait_until_async(
                lambda: not pool.queue.idle_slots(), what="the worker taking the slow render"
            )
            pool.warm_scene(scene)
            await pool.render(RenderRequest.model_validate(_probe(scene)))
            await slow
            await _counted(pool, "warmup_hit", 1)  # the worker's own answer: it held S
            stats = pool.stats()
            assert stats["scene_imports_render"] == 1
            assert stats.get("warmup_imported", 0) == 0
        finally:
            await pool.stop()

    # renders of 16² and more are slow, the 8² probes stay quick
    with hooks_in_environ({"CPTEST_RENDER_DELAY_S": "1", "CPTEST_RENDER_DELAY_MIN_SIZE": "16"}):
        asyncio.run(go())


def test_pending_warm_ups_are_bounded_and_the_oldest_goes() -> None:
    pending = Warmups()
    ids = [f"{i:064x}" for i in range(PENDING + 2)]
    kept = [pending.post(i) for i in ids]
    assert kept == [True] * PENDING + [False, False]
    assert pending.post(ids[-1])  # already pending: not added twice
    assert [pending.next() for _ in range(PENDING + 1)] == [*ids[2:], None]
