"""The scene store (LRU, budget, pins), the CLI's .gltf packing and the queue's scene affinity,
without HTTP or GL."""

from __future__ import annotations

import base64
import hashlib
import json
import threading
from pathlib import Path
from typing import Any

import pytest

from app.store.content import ContentStore
from app.workers.base import Priority
from app.workers.job_queue import Job, JobQueue
from renderer.request import RenderRequest
from renderer.scenefile import SceneFileError, load_scene_file, resolve_scene_paths
from tests.gltf.samples import SAMPLES
from tests.waiting import wait_until

SHARED = SAMPLES


def _put(store: ContentStore, data: bytes) -> str:
    scene_id = hashlib.sha256(data).hexdigest()
    tmp = store.tmp_path()
    tmp.write_bytes(data)
    store.put(scene_id, tmp, {"id": scene_id, "media_type": "model/gltf-binary"})
    return scene_id


def _store(tmp_path: Path, max_bytes: int) -> ContentStore:
    store = ContentStore(tmp_path / "scenes", max_bytes)
    store.open_sync()
    return store


def test_the_store_is_content_addressed_and_survives_a_restart(tmp_path: Path) -> None:
    store = _store(tmp_path, 1 << 20)
    scene_id = _put(store, b"glTF-one")
    assert store.read(scene_id) == b"glTF-one"
    assert store.info(scene_id) == {"id": scene_id, "media_type": "model/gltf-binary"}
    again = _store(tmp_path, 1 << 20)
    assert again.has(scene_id) and again.read(scene_id) == b"glTF-one"
    with pytest.raises(KeyError):
        again.read("0" * 64)
    assert again.delete(scene_id) and not again.has(scene_id)
    assert not store.file_path(scene_id).exists() and not store.info_path(scene_id).exists()


def test_the_least_recently_used_unpinned_scene_is_evicted(tmp_path: Path) -> None:
    blob = b"x" * 1000
    store = _store(tmp_path, 2600)  # room for two files and their summaries
    first = _put(store, blob + b"1")
    second = _put(store, blob + b"2")
    store.read(first)  # now `second` is the least recently used
    third = _put(store, blob + b"3")
    assert store.has(first) and store.has(third) and not store.has(second)
    assert not store.file_path(second).exists()
    assert store.bytes <= 2600


def test_a_pinned_scene_is_never_evicted(tmp_path: Path) -> None:
    blob = b"y" * 1000
    store = _store(tmp_path, 2600)
    pinned = _put(store, blob + b"1")
    store.pin(pinned)
    for i in range(2, 6):
        _put(store, blob + str(i).encode())
    assert store.has(pinned) and store.read(pinned) == blob + b"1"
    store.unpin(pinned)
    _put(store, blob + b"8")
    _put(store, blob + b"9")  # two newer files: the unpinned one is the oldest now
    assert not store.has(pinned)


def test_a_file_alone_over_the_budget_is_still_kept(tmp_path: Path) -> None:
    store = _store(tmp_path, 100)
    big = _put(store, b"z" * 5000)
    assert store.has(big)


def test_torn_entries_and_stale_uploads_are_dropped_on_open(tmp_path: Path) -> None:
    store = _store(tmp_path, 1 << 20)
    kept = _put(store, b"kept")
    torn = hashlib.sha256(b"torn").hexdigest()
    store.file_path(torn).parent.mkdir(parents=True, exist_ok=True)
    store.file_path(torn).write_bytes(b"torn")  # bytes without a summary
    stale = store.tmp_path()
    stale.write_bytes(b"half an upload")
    again = _store(tmp_path, 1 << 20)
    assert again.has(kept) and not again.has(torn)
    assert not store.file_path(torn).exists() and not stale.exists()


def test_a_gltf_with_relative_files_is_packed_into_data_uris(tmp_path: Path) -> None:
    (tmp_path / "sub dir").mkdir()
    (tmp_path / "sub dir" / "mesh.bin").write_bytes(b"\x01\x02\x03\x04")
    (tmp_path / "tex.png").write_bytes(b"\x89PNG fake")
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": 4, "uri": "sub%20dir/mesh.bin"}],
        "images": [{"uri": "tex.png"}],
    }
    (tmp_path / "scene.gltf").write_text(json.dumps(doc))
    found = load_scene_file(tmp_path / "scene.gltf")
    packed = json.loads(found.data)
    assert found.media_type == "model/gltf+json"
    assert found.scene_id == hashlib.sha256(found.data).hexdigest()
    buffer_uri = packed["buffers"][0]["uri"]
    assert buffer_uri.startswith("data:application/octet-stream;base64,")
    assert base64.b64decode(buffer_uri.split(",", 1)[1]) == b"\x01\x02\x03\x04"
    assert packed["images"][0]["uri"].startswith("data:image/png;base64,")
    # The same input packs to the same bytes (the id is stable).
    assert load_scene_file(tmp_path / "scene.gltf").data == found.data


def test_a_self_contained_file_keeps_its_bytes_and_a_missing_neighbour_is_named(
    tmp_path: Path,
) -> None:
    glb = SHARED / "BoxVertexColors" / "BoxVertexColors.glb"
    found = load_scene_file(glb)
    assert found.data == glb.read_bytes() and found.media_type == "model/gltf-binary"
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4, "uri": "gone.bin"}]}
    (tmp_path / "broken.gltf").write_text(json.dumps(doc))
    with pytest.raises(SceneFileError, match=r"buffers\[0\]\.uri"):
        load_scene_file(tmp_path / "broken.gltf")
    doc["buffers"][0]["uri"] = "https://example.org/x.bin"
    (tmp_path / "remote.gltf").write_text(json.dumps(doc))
    with pytest.raises(SceneFileError, match="not a relative file URI"):
        load_scene_file(tmp_path / "remote.gltf")


def test_a_request_names_its_file_by_a_path_relative_to_itself(tmp_path: Path) -> None:
    glb = (SHARED / "BoxVertexColors" / "BoxVertexColors.glb").read_bytes()
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "box.glb").write_bytes(glb)
    scene_id = hashlib.sha256(glb).hexdigest()
    short: dict[str, Any] = {"scene": {"gltf": "models/box.glb"}}
    files = resolve_scene_paths(short, tmp_path)
    assert short["scene"]["gltf"] == scene_id and list(files) == [scene_id]
    long: dict[str, Any] = {"scene": {"gltf": {"id": "models/box.glb", "lights": False}}}
    resolve_scene_paths(long, tmp_path)
    assert long["scene"]["gltf"] == {"id": scene_id, "lights": False}
    by_id: dict[str, Any] = {"scene": {"gltf": scene_id}}
    assert resolve_scene_paths(by_id, tmp_path) == {} and by_id["scene"]["gltf"] == scene_id


class _Holder:
    def __init__(self, scenes: tuple[str, ...]) -> None:
        self.scenes = scenes

    def holds(self, scene_id: str) -> bool:
        return scene_id in self.scenes


def _job(scene_id: str | None) -> Job:
    scene: dict[str, Any] = {} if scene_id is None else {"gltf": scene_id}
    return Job(RenderRequest.model_validate({"size": 2, "scene": scene}), Priority.INTERACTIVE)


def test_an_idle_slot_leaves_a_job_to_the_idle_slot_that_holds_its_scene() -> None:
    queue = JobQueue({Priority.INTERACTIVE: 8, Priority.BATCH: 8}, retry_after_s=1)
    a, b = "a" * 64, "b" * 64
    holder_a, holder_b = _Holder((a,)), _Holder((b,))
    taken: dict[str, str | None] = {}

    def wait_for_job(name: str, holder: _Holder) -> None:
        job = queue.take(timeout=5, holder=holder)
        taken[name] = job.scene if job else None

    threads = [
        threading.Thread(target=wait_for_job, args=("A", holder_a)),
        threading.Thread(target=wait_for_job, args=("B", holder_b)),
    ]
    for t in threads:
        t.start()
    wait_until(lambda: queue.idle_slots() == 2, what="both slots idle in take()")
    queue.put(_job(b))
    queue.put(_job(a))
    for t in threads:
        t.join(timeout=10)
    assert taken == {"A": a, "B": b}
    assert queue.affinity_hits == 2


def test_a_job_whose_scene_no_idle_slot_holds_goes_to_any_slot() -> None:
    queue = JobQueue({Priority.INTERACTIVE: 8, Priority.BATCH: 8}, retry_after_s=1)
    queue.put(_job("c" * 64))
    queue.put(_job(None))
    first = queue.take(timeout=1, holder=_Holder(("a" * 64,)))
    second = queue.take(timeout=1, holder=_Holder(()))
    assert first is not None and first.scene == "c" * 64
    assert second is not None and second.scene is None


def test_an_importer_bug_is_still_the_files_422(tmp_path: Path, monkeypatch: Any) -> None:
    import renderer.gltf
    from app.scenes.inspect import inspect_file
    from renderer.limits import RenderLimits

    def broken(data: bytes, **_: Any) -> None:
        raise IndexError("list index out of range")

    monkeypatch.setattr(renderer.gltf, "inspect_gltf", broken)
    path = tmp_path / "upload.glb"
    path.write_bytes(b"glTF")
    assert inspect_file(str(path), RenderLimits()) == (
        "bug",
        "body",
        "IndexError: list index out of range",
    )
