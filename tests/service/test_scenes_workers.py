"""Workers keep scenes hot: the pool sends the next probe of a scene to the worker that
rendered it, and there it costs only its render (render_ms ratio, not a wall-clock limit)."""

from __future__ import annotations

import asyncio
import hashlib
import time
from pathlib import Path

import numpy as np
import pytest

from app.scenes.source import StoreSceneSource
from app.workers import ProcessPool, SceneRefused
from app.workers.worker import WorkerOptions
from renderer.request import RenderRequest
from tests.gltf.builder import GltfBuilder, quad_arrays

TEXTURE = 1024  # texels per edge: decoding and uploading four of these is the cold cost


def _textured_scene() -> bytes:
    """Four quads around the origin, each with its own mipmapped texture."""
    b = GltfBuilder()
    y, x = np.mgrid[0:TEXTURE, 0:TEXTURE]
    rng = np.random.default_rng(3)
    for k in range(4):
        rgba = np.zeros((TEXTURE, TEXTURE, 4), np.uint8)
        rgba[..., 0] = (x * 255 // TEXTURE + k * 40) % 256
        rgba[..., 1] = (y * 255 // TEXTURE) % 256
        rgba[..., 2] = rng.integers(0, 256, (TEXTURE, TEXTURE), dtype=np.uint8)  # noise: work
        rgba[..., 3] = 255
        tex = b.add_texture(b.add_image(rgba))
        mat = b.add_material(base_color_texture=b.tex(tex), metallic=0.0)
        pos, uv, idx = quad_arrays(2.0, 2.0)
        mesh = b.add_mesh([b.primitive(pos, indices=idx, uv0=uv, material=mat)])
        angle = k * np.pi / 2
        rotation = (0.0, float(np.sin(angle / 2)), 0.0, float(np.cos(angle / 2)))
        b.add_node(
            mesh=mesh, rotation=rotation, translation=(3 * np.sin(angle), 0, -3 * np.cos(angle))
        )
    return b.glb()


def _store(root: Path, data: bytes) -> str:
    scene_id = hashlib.sha256(data).hexdigest()
    path = root / "objects" / scene_id[:2] / scene_id
    path.parent.mkdir(parents=True)
    path.write_bytes(data)
    return scene_id


def test_the_next_probe_of_a_scene_goes_to_the_worker_that_holds_it(tmp_path: Path) -> None:
    scene_id = _store(tmp_path / "scenes", _textured_scene())
    pool = ProcessPool(
        workers=2,
        queue_size=8,
        batch_queue_size=8,
        deadline_s=120,
        recycle_after=1000,
        retry_after_s=1,
        options=WorkerOptions(
            scene_source=StoreSceneSource(tmp_path / "scenes"), scene_cache_bytes=256 << 20
        ),
    )

    def probe(x: float) -> RenderRequest:
        return RenderRequest.model_validate(
            {"size": 16, "position": [x, 0.0, 0.0], "scene": {"gltf": scene_id}}
        )

    async def go() -> None:
        await pool.start()
        try:
            deadline = time.monotonic() + 120
            while sum(w.state == "ready" for w in pool.status().workers) < 2:
                assert time.monotonic() < deadline, pool.status()
                await asyncio.sleep(0.05)
            async def both_free() -> None:
                # Affinity applies among free workers: a slot that has just delivered its
                # result is back in the queue's idle list a moment later.
                while pool.queue.idle_slots() < 2:
                    assert time.monotonic() < deadline, pool.status()
                    await asyncio.sleep(0.01)

            await both_free()
            cold = await pool.render(probe(0.0))
            warm = []
            for i in range(1, 5):
                await both_free()
                warm.append(await pool.render(probe(0.1 * i)))
            # Every later probe went to the worker that imported the scene, although the
            # other one was idle too (without affinity the other slot, waiting longer, wins).
            assert {out.worker_pid for out in warm} == {cold.worker_pid}
            assert pool.stats()["scene_affinity_hits"] == len(warm)
            best_warm = min(out.render_ms for out in warm)
            ratio = cold.render_ms / best_warm
            print(f"cold {cold.render_ms:.1f} ms, warm {best_warm:.1f} ms: {ratio:.1f}x")
            assert ratio > 2.0, (cold.render_ms, [out.render_ms for out in warm])
            # A plain request (no scene) may go to either worker: affinity holds nothing back.
            plain = await pool.render(RenderRequest(size=4))
            assert plain.data.startswith(b"\x89PNG")
        finally:
            await pool.stop()

    asyncio.run(go())


def test_a_scene_gone_from_the_store_is_refused_as_bad_input_not_a_failure(
    tmp_path: Path,
) -> None:
    """The check before rendering and the render are not atomic: a scene deleted in between
    must be a 422 (SceneRefused), never a 500, and must not count against the worker."""
    pool = ProcessPool(
        workers=1,
        queue_size=4,
        batch_queue_size=4,
        deadline_s=60,
        recycle_after=1000,
        retry_after_s=1,
        options=WorkerOptions(scene_source=StoreSceneSource(tmp_path / "scenes")),
    )
    gone = RenderRequest.model_validate({"size": 4, "scene": {"gltf": "ab" * 32}})

    async def go() -> None:
        await pool.start()
        try:
            for _ in range(4):  # more than FAILURES_BEFORE_REPLACING: the worker stays
                with pytest.raises(SceneRefused) as refused:
                    await pool.render(gone)
                assert refused.value.field == "scene.gltf"
            assert pool.stats().get("restart_failing", 0) == 0
            assert (await pool.render(RenderRequest(size=4))).data.startswith(b"\x89PNG")
        finally:
            await pool.stop()

    asyncio.run(go())
