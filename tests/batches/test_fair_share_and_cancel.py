"""A 200-item batch does not starve POST /cubemap, and DELETE stops the pending items.

The slow server's workers sleep SLOW_RENDER_S before each render, so the batch runs for
about 10 s on two workers. A design that queued the whole batch ahead of (or alongside)
interactive work would make each single request wait seconds; the runner keeps only a few
batch items in flight at batch priority, so a single waits for at most those renders.
"""

from __future__ import annotations

from tests.service.conftest import LiveServer, unique_request

from .conftest import (
    all_items,
    archive,
    grid_batch,
    manifest,
    state,
    submit,
    wait_for,
)

# Counted in renders, not seconds: while one single request is answered, the workers may
# finish the batch renders in flight (two per worker: one running, one queued) and a few
# more on the other worker during the single's own render. Without the fair share it would
# wait behind the ~190 queued ones. The bound sits far from both, whatever the machine speed.
BATCH_RENDERS_PER_SINGLE = 8


def test_single_requests_answer_promptly_during_a_200_item_batch(slow_server: LiveServer) -> None:
    with slow_server.client() as http:
        created = submit(http, grid_batch((10, 5, 4)))
        assert created["total"] == 200
        before = wait_for(http, created["id"], until=lambda s: s["done"] >= 4)
        behind = []  # batch renders finished while each single request waited
        for _ in range(6):
            renders = slow_server.renders()
            single = http.post("/cubemap", json=unique_request(size=32))
            behind.append(slow_server.renders() - renders - 1)  # less the single's own
            assert single.status_code == 200 and single.headers["x-cache"] == "miss"
        after = state(http, created["id"], limit=0)
        assert not after["ended"] and after["done"] < 200, "the batch ended too soon to tell"
        assert after["done"] > before["done"], "the batch should progress meanwhile"
        assert max(behind) <= BATCH_RENDERS_PER_SINGLE, behind
        http.delete(f"/batches/{created['id']}")
        wait_for(http, created["id"])


def test_cancel_stops_pending_items(slow_server: LiveServer) -> None:
    with slow_server.client() as http:
        created = submit(http, grid_batch((5, 4, 2)))
        batch_id = created["id"]
        wait_for(http, batch_id, until=lambda s: s["done"] >= 3)
        cancelled = http.delete(f"/batches/{batch_id}")
        assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
        final = wait_for(http, batch_id)
        # Ended: the items that were rendering have finished. Nothing is left to render:
        # no worker busy, no batch job queued (the server's own gauges, not a wait).
        renders = slow_server.renders()
        assert slow_server.metric("cubeprobe_workers", state="busy") == 0
        assert slow_server.metric("cubeprobe_queue_depth", priority="batch") == 0
        assert slow_server.renders() == renders, "nothing renders after the cancel settles"
        assert final["status"] == "cancelled" and final["failed"] == 0
        assert final["done"] + final["cancelled"] == 40
        assert 3 <= final["done"] < 40 and final["cancelled"] > 0
        items = all_items(http, batch_id)
        done = [i for i in items if i["status"] == "done"]
        assert {i["status"] for i in items} == {"done", "cancelled"}
        assert all(i["url"] is None for i in items if i["status"] == "cancelled")
        zf = archive(http, batch_id)
        doc = manifest(zf)
        assert doc["count"] == len(done) == final["done"]
        assert zf.namelist() == [p["file"] for p in doc["probes"]] + ["manifest.json"]
        assert [p["index"] for p in doc["probes"]] == [i["index"] for i in done]
        assert {m["status"] for m in doc["missing"]} == {"cancelled"}
        assert len(doc["missing"]) == final["cancelled"]
        again = http.delete(f"/batches/{batch_id}")
        assert again.status_code == 200 and again.json()["done"] == final["done"]
        events = http.get(created["events_url"]).text
        assert "event: end" in events and '"status":"cancelled"' in events
