"""Fixtures for scale-out tests: Debian's redis-server on a free loopback port, `cubeprobe
worker` processes (Celery, prefork) and `cubeprobe serve` replicas pointed at them. Every
process is stopped by its fixture; every wait has a deadline."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import AbstractContextManager, ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.hooks import hook_env, split_hooks
from tests.service.conftest import CUBEPROBE, LiveServer, free_port, run_server
from tests.setup_steps import need_module, need_program

redis = need_module("redis")
# Workers and replicas run the venv's `cubeprobe` script, whose editable install may point
# at another checkout: this tree goes first on their path, so they run the code under test.
_ROOT = str(Path(__file__).resolve().parents[2])
os.environ["PYTHONPATH"] = os.pathsep.join(
    [_ROOT, *(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != _ROOT)]
)
REDIS_SERVER = shutil.which("redis-server") or "/usr/bin/redis-server"  # need_program at use
START_S = 90.0
SLOW_S = 0.5  # render delay of the shared cluster's workers: renders overlap for sure
KILL_EXPOSURE = 7.25  # a request with this exposure kills the worker process rendering it


@dataclass
class RedisServer:
    port: int
    dir: Path
    proc: subprocess.Popen[bytes] | None = None
    aof: bool = False  # the documented set-up's append-only file (compose.yaml's flags)

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def client(self) -> Any:
        return redis.Redis(port=self.port, socket_connect_timeout=1)

    def start(self) -> None:
        log = open(self.dir / f"redis-{self.port}.log", "ab")
        self.proc = subprocess.Popen(
            [REDIS_SERVER, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "yes" if self.aof else "no", "--appendfsync", "everysec",
             "--dir", str(self.dir), "--protected-mode", "no"],
            stdout=log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        deadline = time.monotonic() + 20
        while True:
            try:
                if self.client().ping():
                    return
            except (redis.exceptions.ConnectionError, redis.exceptions.BusyLoadingError):
                pass  # BusyLoadingError: still reading its append-only file
            if time.monotonic() > deadline:
                pytest.fail("redis-server did not start")
            time.sleep(0.05)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.proc = None


@contextmanager
def run_redis(tmp: Path, aof: bool = False) -> Iterator[RedisServer]:
    if not Path(REDIS_SERVER).exists():
        need_program("redis-server")  # fails naming `make test-deps` (test-system-packages.txt)
    server = RedisServer(free_port(), tmp, aof=aof)
    server.start()
    try:
        yield server
    finally:
        server.stop()


def worker_processes(r: RedisServer) -> list[dict[str, Any]]:
    """The pool processes' heartbeat records (app/scaleout/process.py's heartbeat)."""
    client = r.client()
    names = list(client.scan_iter(match="cubeprobe:worker:*"))
    return [json.loads(v) for v in client.mget(names) if v] if names else []


@dataclass
class Worker:
    proc: subprocess.Popen[bytes]
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


@contextmanager
def run_worker(
    r: RedisServer, tmp: Path, concurrency: int = 1, expect: int | None = None, **settings: Any
) -> Iterator[Worker]:
    """`cubeprobe worker`; waits until `expect` (all) processes of the cluster are ready."""
    settings, hooks = split_hooks(settings)  # test_<name>: a test hook (tests/hooks)
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    for name, value in settings.items():
        env[f"CUBEPROBE_{name.upper()}"] = str(value)
    env = hook_env(env, hooks)
    log_path = tmp / f"worker-{time.monotonic_ns()}.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(
            [CUBEPROBE, "worker", "--broker", r.url, "--concurrency", str(concurrency),
             "--log-level", "warning"],
            env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
    worker = Worker(proc, log_path)
    try:
        wait_for_processes(r, expect or concurrency, worker)
        yield worker
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # warm shutdown: main and its pool
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)


def wait_for_processes(r: RedisServer, n: int, worker: Worker | None = None) -> None:
    """Until exactly n processes are listed, all with a GL context (a killed one's record
    lingers until its heartbeat key expires)."""
    deadline = time.monotonic() + START_S
    while True:
        found = worker_processes(r)
        if len(found) == n and all(p["state"] in ("ready", "busy") for p in found):
            return
        if worker is not None and worker.proc.poll() is not None:
            pytest.fail(f"worker exited:\n{worker.log()[-3000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"{n} worker processes not ready in {START_S} s: {found}")
        time.sleep(0.1)


def enter_together(stack: ExitStack, *managers: AbstractContextManager[Any]) -> list[Any]:
    """Enter the managers side by side (process starts that wait for one another, such as a
    replica that is ready once it sees a worker); what each yields, in order."""
    with ThreadPoolExecutor(len(managers)) as starts:
        futures = [starts.submit(stack.enter_context, m) for m in managers]
        return [f.result() for f in futures]


@dataclass
class Cluster:
    redis: RedisServer
    a: LiveServer
    b: LiveServer


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    """Redis, two worker processes (two `cubeprobe worker`s) and two API replicas."""
    tmp = tmp_path_factory.mktemp("cluster")
    with ExitStack() as stack:
        r = stack.enter_context(run_redis(tmp))
        slow = {"test_render_delay_s": SLOW_S, "test_kill_on_exposure": KILL_EXPOSURE}
        for name in ("a", "b"):
            (tmp / name).mkdir()
        started = enter_together(
            stack,
            run_worker(r, tmp, expect=2, **slow),
            run_worker(r, tmp, expect=2, **slow),
            *(
                run_server(tmp / name, broker_url=r.url, workers=0, render_deadline_s=20)
                for name in ("a", "b")
            ),
        )
        yield Cluster(r, *started[2:])
