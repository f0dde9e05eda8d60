"""A server killed outright leaves no process behind: the upload inspectors and big-body
validators (ProcessPoolExecutor children, which never see EOF on their own call queue) and
the spawn resource tracker all end within seconds."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from tests.waiting import wait_until

from .conftest import run_server, unique_request

pytestmark = pytest.mark.slow


def _children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited; whoever adopted it reaps it


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_killing_the_server_ends_its_helper_processes(tmp_path: Path) -> None:
    with run_server(tmp_path, workers=1) as live:
        # a body over 256 KiB is validated in a child process: that pool starts too
        mesh = {"type": "mesh", "positions": [[0.0, 0.0, -3.0 - i * 1e-4] for i in range(24000)]}
        body = unique_request(size=4)
        body["scene"]["objects"].append(mesh)
        with live.client() as http:
            assert http.post("/cubemap", json=body).status_code in (200, 422)

        def helpers_up() -> set[int]:  # the scene and image inspectors start in the background
            found = {p for p in _children(live.proc.pid) if _alive(p)}
            # a render worker, a resource tracker and at least two pool children
            return found if len(found) >= 4 else set()

        helpers = wait_until(helpers_up, what="four helper processes")
        os.kill(live.proc.pid, signal.SIGKILL)  # the server alone, not its process group
        live.proc.wait(timeout=10)
        try:
            wait_until(lambda: not any(_alive(p) for p in helpers), what="the helpers to end")
        except pytest.fail.Exception:
            pass  # named below, with their command lines
        left = {p: Path(f"/proc/{p}/cmdline").read_bytes()[:120] for p in helpers if _alive(p)}
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        assert not left, left
