"""A 200-item batch does not starve POST /cubemap, and DELETE stops the pending items.

The slow server's workers sleep SLOW_RENDER_S before each render, so the batch runs for
about 10 s on two workers. A design that queued the whole batch ahead of (or alongside)
interactive work would make each single request wait seconds; the runner keeps only a few
batch items in flight at batch priority, so a single waits for at most those renders.
"""

from __future__ import annotations

import statistics
import time

from tests.service.conftest import LiveServer, unique_request

from .conftest import (
    SLOW_RENDER_S,
    all_items,
    archive,
    grid_batch,
    manifest,
    state,
    submit,
    wait_for,
)

# A single request waits for the batch renders in flight (one render time, two workers)
# and its own render: about 2 render times. Without the fair share it would wait for the
# ~190 queued renders (about 10 s). The bounds sit far from both, for a loaded CI machine.
SINGLE_BOUND_S = 30 * SLOW_RENDER_S


def test_single_requests_answer_promptly_during_a_200_item_batch(slow_server: LiveServer) -> None:
    with slow_server.client() as http:
        created = submit(http, grid_batch((10, 5, 4)))
        assert created["total"] == 200
        before = wait_for(http, created["id"], until=lambda s: s["done"] >= 4)
        latencies = []
        for _ in range(6):
            started = time.monotonic()
            single = http.post("/cubemap", json=unique_request(size=32))
            latencies.append(time.monotonic() - started)
            assert single.status_code == 200 and single.headers["x-cache"] == "miss"
        after = state(http, created["id"], limit=0)
        assert not after["ended"] and after["done"] < 200, "the batch ended too soon to tell"
        assert after["done"] > before["done"], "the batch should progress meanwhile"
        # Without fair share each would wait for the ~190 queued renders: about 10 s.
        assert max(latencies) < SINGLE_BOUND_S, latencies
        assert statistics.median(latencies) < 15 * SLOW_RENDER_S, latencies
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
        renders = slow_server.renders()
        time.sleep(4 * SLOW_RENDER_S)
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
