"""Scale-out speed: what the remote path adds, and hits through two replicas.

On one machine: redis-server on a free port, one `cubeprobe worker` (one process), a
local-pool replica L (one worker process, as the reference), remote replicas A and C
(memory tier on) and B (memory and disk tiers off, so every hit it serves comes from the
shared Redis tier).

- Miss at N=64: one client POSTs distinct requests to L and A in turns (same load for both);
  the remote path's added latency is p50(A) - p50(L). Goal: at most 5 ms.
- Hit: the same request POSTed to L (its memory tier) and B (the shared tier), in turns.
- Hit throughput: 64 keep-alive clients GET a stored result from A alone, then 32 on each of
  A and C at once.

`run(quick)` returns the printed table; `python -m bench.scaleout_bench [--quick]` prints it.
`--against TREE` (a checkout of another commit, e.g. `git archive main | tar -x -C TREE`)
adds a remote replica and worker running TREE's code on their own Redis database, measured
in the same turns: a before/after of the remote miss from one run.
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import httpx

from bench.processes import free_port, process
from bench.service_bench import _get_load
from renderer.demo import demo_request

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
GOAL_MS = 5.0


@contextmanager
def _redis(tmp: Path) -> Iterator[str]:
    server = shutil.which("redis-server")
    if server is None:
        raise RuntimeError("redis-server is not installed (apt-get install redis-server)")
    port = free_port()
    cmd = [server, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--dir", str(tmp)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        import redis

        deadline = time.monotonic() + 20
        while True:
            try:
                if redis.Redis(port=port).ping():
                    break
            except redis.exceptions.ConnectionError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        yield f"redis://127.0.0.1:{port}/0"
    finally:
        proc.kill()
        proc.wait(timeout=10)


def _env(tree: Path = ROOT, **settings: Any) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    # the venv's `cubeprobe` script may be an editable install of another checkout: the
    # servers and the worker run this tree's code (or the baseline's), not that one
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tree), env.get("PYTHONPATH")]))
    env.update({f"CUBEPROBE_{k.upper()}": str(v) for k, v in settings.items()})
    return env


def _serve(stack: ExitStack, tmp: Path, name: str, tree: Path = ROOT, **settings: Any) -> str:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    settings.setdefault("log_level", "warning")
    env = _env(tree, port=port, data_dir=tmp / name, **settings)
    cmd = [str(BIN / "cubeprobe"), "serve"]
    stack.enter_context(process(cmd, env, f"{url}/readyz", tmp / f"{name}.log"))
    return url


def _worker(stack: ExitStack, tmp: Path, broker: str, tree: Path = ROOT) -> None:
    cmd = [str(BIN / "cubeprobe"), "worker", "--broker", broker, "--concurrency", "1",
           "--log-level", "warning"]  # fmt: skip
    with open(tmp / f"worker-{tree.name}.log", "wb") as out:
        proc = subprocess.Popen(cmd, env=_env(tree), cwd=tree, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip

    def stop() -> None:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()

    stack.callback(stop)


def _logged(log: Path, n: int) -> tuple[list[float], list[float]]:
    """For each of the last n POST /cubemap in the server's access log: seconds in the
    server less the worker's render (`ms - render_ms`: the path's own cost, without the
    render, whose time varies most on a loaded machine), and the render's seconds."""
    spent, renders = [], []
    for line in log.read_text().splitlines():
        if '"route": "/cubemap"' in line and '"render_ms"' in line:
            entry = json.loads(line)
            spent.append((entry["ms"] - entry["render_ms"]) / 1e3)
            renders.append(entry["render_ms"] / 1e3)
    return spent[-n:], renders[-n:]


def _p50(values: list[float]) -> float:
    values = sorted(values)
    return values[len(values) // 2] * 1e3


def _interleaved(
    urls: list[str], bodies: Iterator[dict[str, Any]], n: int, expect: str
) -> list[list[float]]:
    """n POSTs to each url, in turns; seconds per request, per url. The order rotates each
    turn, so that no url always follows another (and the tail of its work)."""
    clients = [httpx.Client(base_url=u, timeout=60) for u in urls]
    times: list[list[float]] = [[] for _ in urls]
    try:
        for turn in range(n):
            body = next(bodies)
            for j in range(len(clients)):
                i = (turn + j) % len(clients)
                http = clients[i]
                started = time.perf_counter()
                answer = http.post("/cubemap", json=body)
                elapsed = time.perf_counter() - started
                if answer.status_code != 200 or answer.headers["x-cache"] != expect:
                    raise RuntimeError(f"{urls[i]}: {answer.status_code} {answer.text[:200]}")
                times[i].append(elapsed)
    finally:
        for http in clients:
            http.close()
    return times


def run(quick: bool = False, against: Path | None = None) -> str:
    n = 40 if quick else 200
    seconds = 3.0 if quick else 8.0
    base = {**demo_request(), "size": 64}
    lines = []
    with tempfile.TemporaryDirectory(prefix="cubeprobe-scale-") as tmp_s, ExitStack() as stack:
        tmp = Path(tmp_s)
        broker = stack.enter_context(_redis(tmp))
        _worker(stack, tmp, broker)
        remote: dict[str, Any] = {"broker_url": broker, "workers": 0}
        logged: dict[str, Any] = {"log_level": "info"}  # access logs: time in the server
        local = _serve(stack, tmp, "local", workers=1, **logged)
        a = _serve(stack, tmp, "a", **remote, **logged)
        misses = [local, a]
        if against is not None:  # the baseline's own worker and queues: database 1
            other = broker.removesuffix("/0") + "/1"
            _worker(stack, tmp, other, against)
            misses.append(
                _serve(stack, tmp, "baseline", against, broker_url=other, workers=0, **logged)
            )
        b = _serve(stack, tmp, "b", memory_cache_bytes=0, disk_cache_bytes=0, **remote)
        c = _serve(stack, tmp, "c", **remote)

        def distinct() -> Iterator[dict[str, Any]]:
            i = 0
            while True:
                i += 1
                yield {**base, "exposure": 1.0 + i * 1e-6}  # a new key each time

        keys = distinct()
        _interleaved(misses, keys, 5, "miss")  # warm every path
        t_local, t_remote, *t_base = _interleaved(misses, keys, n, "miss")
        added = _p50(t_remote) - _p50(t_local)
        lines.append("case                                   p50 ms   added ms  goal")
        lines.append(f"miss N=64, local pool (L)            {_p50(t_local):8.2f}")
        lines.append(f"miss N=64, remote worker (A)         {_p50(t_remote):8.2f}   {added:8.2f}"
                     f"  <= {GOAL_MS:g} {'met' if added <= GOAL_MS else 'NOT met'}")  # fmt: skip
        for t in t_base:
            lines.append(f"miss N=64, remote, --against tree    {_p50(t):8.2f}   "
                         f"{_p50(t) - _p50(t_local):8.2f}")  # fmt: skip
        access = [_logged(tmp / f"{name}.log", n) for name in ("local", "a", "baseline")[
            : len(misses)]]  # fmt: skip
        spent = [s for s, _ in access]
        for label, values in zip(("L", "A", "--against"), spent, strict=False):
            lines.append(f"  in the server less render, {label:9s} {_p50(values):8.2f}   "
                         f"{_p50(values) - _p50(spent[0]):8.2f}")  # fmt: skip
        for label, (_, renders) in zip(("L", "A", "--against"), access, strict=False):
            lines.append(f"  the render alone, {label:18s} {_p50(renders):8.2f}")

        hit = {**base, "exposure": 0.5}
        first = httpx.post(f"{local}/cubemap", json=hit, timeout=60)
        httpx.post(f"{a}/cubemap", json=hit, timeout=60)  # into the shared tier
        same = iter(lambda: hit, None)
        t_mem, t_shared = _interleaved([local, b], same, n, "hit")
        lines.append(f"hit, local memory tier (L)           {_p50(t_mem):8.2f}")
        lines.append(f"hit, shared Redis tier (B)           {_p50(t_shared):8.2f}   "
                     f"{_p50(t_shared) - _p50(t_mem):8.2f}")  # fmt: skip

        path = first.headers["location"]
        size = len(first.content)
        httpx.get(f"{c}{path}", timeout=10)  # C copies it into its memory tier
        one = _get_load(a, path, seconds, size, clients=64)

        async def both() -> tuple[Any, ...]:
            return await asyncio.gather(
                asyncio.to_thread(_get_load, a, path, seconds, size, 32),
                asyncio.to_thread(_get_load, c, path, seconds, size, 32),
            )

        two = asyncio.run(both())
        rate_two = sum(r.rate for r in two)
        lines.append("")
        lines.append(f"GET hits ({size} B), 64 clients      requests/s   p50 ms")
        lines.append(f"  one replica (A)                   {one.rate:10.0f} {one.p50_ms:8.2f}")
        lines.append(f"  two replicas (A + C, 32 each)     {rate_two:10.0f} "
                     f"{max(r.p50_ms for r in two):8.2f}   {rate_two / one.rate:.2f}x")  # fmt: skip
        lines.append(f"  ({os.cpu_count()} cores, shared by the clients, replicas, Redis)")
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bench.scaleout_bench")
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--against", type=Path, help="a baseline checkout, measured alongside")
    args = parser.parse_args()
    print(run(quick=args.quick, against=args.against.resolve() if args.against else None))
