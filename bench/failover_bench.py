"""Failover speed: how soon a stopped worker machine's task is noticed and rendered by
another, and what the task leases leave of the remote miss's cost.

On one machine: redis-server, two `cubeprobe worker`s (one process each, default
CUBEPROBE_TASK_LEASE_S), a remote replica R and a local-pool replica L.

- Trials: a size-256 demo probe (long enough to be mid-render) sent to R; the worker that
  takes it (the owner of its task lease) is stopped at once with SIGSTOP on its whole
  process group. Detected: from the stop until the reaper put the message back (its entry
  gone from kombu's `unacked` hash). Redelivered: until the other worker holds it (its
  lease). Answered: until R answers 200. Then SIGCONT; the late render finishes before the
  next trial. A trial whose render ended before the stop landed is not counted (retried).
- Miss at N=64: distinct requests to L and R in turns, as bench/scaleout_bench.py; the
  remote path's added cost is p50(R) - p50(L) of the time in the server less the render.

`run(quick)` returns the printed table; `python -m bench.failover_bench [--quick]` prints it.
`--against TREE` (e.g. `git archive main | tar -x -C TREE`) adds a remote replica and worker
running TREE's code (no task leases) on Redis database 1 to the miss turns: what the leases
and the reaper add to a remote miss, measured in the same turns.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any, TypeVar

import httpx

from bench.scaleout_bench import (
    BIN,
    GOAL_MS,
    _env,
    _interleaved,
    _logged,
    _p50,
    _redis,
    _serve,
    _worker,
)
from renderer.demo import demo_request

T = TypeVar("T")
LEASES = "cubeprobe:task-lease:*"


def _start_worker(stack: ExitStack, tmp: Path, broker: str, name: str) -> subprocess.Popen[bytes]:
    cmd = [str(BIN / "cubeprobe"), "worker", "--broker", broker, "--concurrency", "1",
           "--log-level", "warning"]  # fmt: skip
    with open(tmp / f"worker-{name}.log", "wb") as out:
        proc = subprocess.Popen(cmd, env=_env(), cwd=tmp, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip

    def stop() -> None:
        os.killpg(proc.pid, signal.SIGCONT)
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)

    stack.callback(stop)
    return proc


def _until(predicate: Callable[[], T], what: str, timeout: float = 120.0) -> T:
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise RuntimeError(f"waited {timeout:g} s for {what}")
        time.sleep(0.005)


def _holders(client: Any) -> dict[str, int]:
    """delivery tag -> the main pid of the worker holding its lease, for the messages still
    unacknowledged (a finished task's lease lingers until it expires)."""
    names = list(client.scan_iter(match=LEASES))
    owners = client.mget(names) if names else []
    held = {
        n.decode().rsplit(":", 1)[1]: int(o.decode().rsplit(":", 1)[1])
        for n, o in zip(names, owners, strict=True)
        if o
    }
    return {tag: pid for tag, pid in held.items() if client.hexists("unacked", tag)}


def _trial(client: Any, replica: str, body: dict[str, Any], mains: set[int]) -> tuple[float, ...]:
    """(detected, redelivered, answered) seconds after the stop; () if the render ended
    before the stop landed."""
    answer: list[httpx.Response] = []
    done = threading.Event()

    def post() -> None:
        answer.append(httpx.post(f"{replica}/cubemap", json=body, timeout=300))
        done.set()

    thread = threading.Thread(target=post)
    thread.start()

    def first_held() -> tuple[str, int] | None:
        return next(iter(_holders(client).items()), None)

    held = _until(first_held, "a task lease")
    assert held is not None
    tag, victim = held
    os.killpg(victim, signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        if done.wait(0.05) or not client.hexists("unacked", tag):  # rendered before the stop
            return ()
        _until(lambda: not client.hexists("unacked", tag), "the reaper")
        detected = time.monotonic() - stopped
        _until(lambda: set(_holders(client).values()) & (mains - {victim}), "the redelivery")
        redelivered = time.monotonic() - stopped
        done.wait(300)
        answered = time.monotonic() - stopped
        if not answer or answer[0].status_code != 200:
            raise RuntimeError(f"no 200 after the redelivery: {answer}")
    finally:
        os.killpg(victim, signal.SIGCONT)
        thread.join(timeout=300)
        _until(lambda: client.hlen("unacked") == 0, "both workers idle")  # the late render too
    return detected, redelivered, answered


def run(quick: bool = False, against: Path | None = None) -> str:
    import redis

    trials = 5 if quick else 20
    n = 40 if quick else 100
    heavy = demo_request()  # size 256: a few hundred ms of render, stopped in its middle
    miss = {**demo_request(), "size": 64}
    lines = []
    with tempfile.TemporaryDirectory(prefix="cubeprobe-failover-") as tmp_s, ExitStack() as stack:
        tmp = Path(tmp_s)
        broker = stack.enter_context(_redis(tmp))
        client = redis.Redis.from_url(broker)
        mains = {_start_worker(stack, tmp, broker, name).pid for name in ("a", "b")}
        _until(lambda: len(list(client.scan_iter(match="cubeprobe:worker:*"))) == 2, "workers")
        logged: dict[str, Any] = {"log_level": "info"}
        local = _serve(stack, tmp, "local", workers=1, **logged)
        remote = _serve(stack, tmp, "remote", broker_url=broker, workers=0, **logged)

        counter = iter(range(1, 10**9))

        def distinct(base: dict[str, Any]) -> Iterator[dict[str, Any]]:
            while True:
                yield {**base, "exposure": 1.0 + next(counter) * 1e-6}  # a new key each time

        heavy_bodies = distinct(heavy)
        results: list[tuple[float, ...]] = []
        skipped = 0
        while len(results) < trials:
            got = _trial(client, remote, next(heavy_bodies), mains)
            if got:
                results.append(got)
            else:
                skipped += 1
                if skipped > 3 * trials:
                    raise RuntimeError("the renders end before SIGSTOP lands: use a bigger one")

        lease_s = 4.0  # CUBEPROBE_TASK_LEASE_S's default, which the workers run with
        lines.append(f"SIGSTOP of the worker holding a size-256 render, {trials} trials "
                     f"(lease {lease_s:g} s)")  # fmt: skip
        lines.append("after the stop                    p50 s    max s")
        for i, label in enumerate(("detected (put back)", "redelivered (held)", "answered 200")):
            values = sorted(r[i] for r in results)
            lines.append(f"  {label:28s} {values[len(values) // 2]:7.2f}  {values[-1]:7.2f}")
        lines.append(f"  (trials retried: render over before the stop: {skipped})")

        urls = [local, remote]
        if against is not None:  # the baseline's own worker and queues: database 1
            other = broker.removesuffix("/0") + "/1"
            _worker(stack, tmp, other, against)
            urls.append(
                _serve(stack, tmp, "baseline", against, broker_url=other, workers=0, **logged)
            )
        bodies = distinct(miss)
        _interleaved(urls, bodies, 5, "miss")  # warm every path
        t_local, t_remote, *t_base = _interleaved(urls, bodies, n, "miss")
        spent_l, _ = _logged(tmp / "local.log", n)
        spent_r, _ = _logged(tmp / "remote.log", n)
        added = _p50(spent_r) - _p50(spent_l)
        lines.append("")
        lines.append(f"miss N=64, {n} in turns                  p50 ms   added ms  goal")
        lines.append(f"  local pool (L)                     {_p50(t_local):8.2f}")
        total = _p50(t_remote) - _p50(t_local)  # the goal, as bench/scaleout_bench.py's
        lines.append(f"  remote worker, leases on (R)       {_p50(t_remote):8.2f}   {total:8.2f}"
                     f"  <= {GOAL_MS:g} {'met' if total <= GOAL_MS else 'NOT met'}")  # fmt: skip
        lines.append(f"  in the server less render, L       {_p50(spent_l):8.2f}")
        lines.append(f"  in the server less render, R       {_p50(spent_r):8.2f}   {added:8.2f}")
        if t_base:
            spent_b, _ = _logged(tmp / "baseline.log", n)
            lines.append(f"  remote, --against tree (no leases) {_p50(t_base[0]):8.2f}   "
                         f"{_p50(t_base[0]) - _p50(t_local):8.2f}")  # fmt: skip
            lines.append(f"  in the server less render, tree    {_p50(spent_b):8.2f}   "
                         f"{_p50(spent_b) - _p50(spent_l):8.2f}")  # fmt: skip
            lines.append(
                f"  leases and reaper: R less tree     {_p50(spent_r) - _p50(spent_b):8.2f}"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bench.failover_bench")
    parser.add_argument("--quick", action="store_true", help="fewer trials and repeats")
    parser.add_argument("--against", type=Path, help="a baseline checkout, measured alongside")
    args = parser.parse_args()
    print(run(quick=args.quick, against=args.against.resolve() if args.against else None))
