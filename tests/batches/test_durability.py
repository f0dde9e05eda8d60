"""Kill -9 the server mid-batch, restart it on the same data directory: the batch completes,
every item is present exactly once, and nothing that was stored is rendered again.

Why the render count is sound: the first server's counter dies with it, so the test counts
what the restart renders instead. Between the two runs it reads the disk store directly (a
result is stored iff its file is in data/cache/objects/). The rule under test is that a
stored item is never rendered again, and every item not stored is rendered exactly once:
so the second server must render exactly `total - stored` times. An item in flight at the
kill may have been rendered by the first server too, but then it was not stored, and it is
counted once here. SQLite must also never call an item done whose result is not stored.
"""

from __future__ import annotations

import os
import signal
import sqlite3
from collections.abc import Callable
from contextlib import AbstractContextManager

from tests.service.conftest import LiveServer

from .conftest import all_items, archive, grid_batch, manifest, submit, wait_for


def test_kill_9_mid_batch_then_resume(
    start_server: Callable[..., AbstractContextManager[LiveServer]],
) -> None:
    body = grid_batch((4, 2, 2))  # 16 items, 0.25 s each on 2 workers: about 2 s
    with start_server(workers=2, test_render_delay_s=0.25) as first:
        with first.client() as http:
            batch_id = submit(http, body)["id"]
            items = all_items(http, batch_id)
            wait_for(http, batch_id, until=lambda s: s["done"] >= 4)
        os.killpg(first.proc.pid, signal.SIGKILL)  # the server and its workers, no clean-up
        first.proc.wait(timeout=10)
        data_dir = first.data_dir

    keys = [i["key"] for i in items]
    assert len(set(keys)) == 16
    objects = data_dir / "cache" / "objects"
    stored = {k for k in keys if (objects / k[:2] / k).is_file()}
    with sqlite3.connect(data_dir / "batches.sqlite3") as db:
        recorded = {
            k
            for (k,) in db.execute(
                "SELECT key FROM items WHERE batch_id = ? AND status = 'done'", (batch_id,)
            )
        }
    assert 4 <= len(recorded) and recorded <= stored, "done in SQLite only after the store"
    assert len(stored) < 16, "the kill should land mid-batch"

    with start_server(workers=2) as second, second.client() as http:
        final = wait_for(http, batch_id)
        assert (final["status"], final["done"], final["failed"]) == ("done", 16, 0)
        after = all_items(http, batch_id)
        assert [i["index"] for i in after] == list(range(16))
        assert [i["key"] for i in after] == keys
        assert all(i["status"] == "done" for i in after)
        assert second.renders() == 16 - len(stored), "a stored item was rendered again"
        zf = archive(http, batch_id)
        names = zf.namelist()
        assert len(names) == 17 and len(set(names)) == 17
        assert [p["key"] for p in manifest(zf)["probes"]] == keys
