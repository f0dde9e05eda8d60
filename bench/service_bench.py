"""Service speed: cache hits against a static-file baseline, and misses (renders per second).

Hits: 64 keep-alive clients GET the stored demo probe (256, horizontal cross) from the
service, then the same bytes from Starlette's StaticFiles under the same uvicorn, in the same
run (and from nginx when it is installed). Goal: at least half the baseline's throughput.
Misses: 2 clients POST distinct N=256 requests; both cores should be busy.

`run(quick)` returns the printed table; `python -m bench.service_bench [--quick]` prints it.
Everything runs on loopback and stops by itself.
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import sys
import tempfile
import textwrap
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

from bench.processes import free_port, process
from renderer.demo import demo_request

BIN = Path(sys.executable).parent
CLIENTS = 64


@dataclass
class Row:
    case: str
    clients: int
    requests: int
    seconds: float
    p50_ms: float
    p99_ms: float
    note: str = ""

    @property
    def rate(self) -> float:
        return self.requests / self.seconds if self.seconds else 0.0


_STATIC_SERVER = textwrap.dedent(
    """
    import sys, uvicorn
    from starlette.applications import Starlette
    from starlette.routing import Mount
    from starlette.staticfiles import StaticFiles
    app = Starlette(routes=[Mount("/static", StaticFiles(directory=sys.argv[1]))])
    uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[2]), access_log=False, log_level="warning")
    """
)

_NGINX_CONF = """
worker_processes 1;
daemon off;
pid {dir}/nginx.pid;
error_log {dir}/nginx-error.log warn;
events {{ worker_connections 1024; }}
http {{
    access_log off;
    client_body_temp_path {dir}/body;
    proxy_temp_path {dir}/proxy;
    fastcgi_temp_path {dir}/fcgi;
    uwsgi_temp_path {dir}/uwsgi;
    scgi_temp_path {dir}/scgi;
    sendfile on;
    keepalive_requests 1000000;
    server {{
        listen 127.0.0.1:{port};
        location /static/ {{ alias {root}/; }}
    }}
}}
"""


# -- load generator ------------------------------------------------------------------------


async def _client(host: str, port: int, path: str, stop_at: float, warm_until: float,
                  latencies: list[float], ends: list[float], expect: int) -> None:  # fmt: skip
    reader, writer = await asyncio.open_connection(host, port, limit=1 << 22)
    request = f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n".encode()
    try:
        while True:
            started = time.perf_counter()
            if started >= stop_at:
                return
            writer.write(request)
            head = await reader.readuntil(b"\r\n\r\n")
            length = 0
            for line in head.split(b"\r\n"):
                if line[:15].lower() == b"content-length:":
                    length = int(line[15:])
            body = await reader.readexactly(length)
            if not head.startswith(b"HTTP/1.1 200") or len(body) != expect:
                raise RuntimeError(f"bad answer from {path}: {head[:80]!r}")
            if started >= warm_until:
                ended = time.perf_counter()
                latencies.append(ended - started)
                ends.append(ended)
    finally:
        writer.close()


def _get_load(url: str, path: str, seconds: float, expect: int, clients: int = CLIENTS) -> Row:
    host, port = url.removeprefix("http://").split(":")

    async def main() -> tuple[list[float], float]:
        latencies: list[float] = []
        ends: list[float] = []
        start = time.perf_counter()
        warm_until = start + min(1.0, seconds / 4)
        stop_at = warm_until + seconds
        await asyncio.gather(
            *(
                _client(host, int(port), path, stop_at, warm_until, latencies, ends, expect)
                for _ in range(clients)
            )
        )
        # The measured window: from the first counted request's start to the last one's end
        # (the requests in flight at stop_at finish after it), not the planned `seconds`.
        return latencies, max(ends, default=warm_until) - warm_until

    try:
        import uvloop

        latencies, measured = uvloop.run(main())
    except ImportError:
        latencies, measured = asyncio.run(main())
    latencies.sort()
    return Row(
        case="",
        clients=clients,
        requests=len(latencies),
        seconds=measured,
        p50_ms=latencies[len(latencies) // 2] * 1e3,
        p99_ms=latencies[int(len(latencies) * 0.99)] * 1e3,
    )


# -- misses --------------------------------------------------------------------------------


def _cpu_times() -> tuple[int, int]:
    fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + fields[4]
    return sum(fields), idle


def _miss_load(url: str, renders_per_client: int, clients: int = 2) -> Row:
    latencies: list[float] = []
    lock = threading.Lock()
    base = demo_request()

    def one(c: int) -> None:
        with httpx.Client(base_url=url, timeout=120) as http:
            for i in range(renders_per_client):
                body = {**base, "exposure": 1.0 + (c * 10_000 + i + 1) * 1e-6}  # new key each time
                t0 = time.perf_counter()
                r = http.post("/cubemap", json=body)
                dt = time.perf_counter() - t0
                if r.status_code != 200 or r.headers.get("x-cache") != "miss":
                    raise RuntimeError(f"expected a rendered 200, got {r.status_code}")
                with lock:
                    latencies.append(dt)

    total0, idle0 = _cpu_times()
    t0 = time.perf_counter()
    threads = [threading.Thread(target=one, args=(c,)) for c in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    elapsed = time.perf_counter() - t0
    total1, idle1 = _cpu_times()
    busy = 1 - (idle1 - idle0) / max(1, total1 - total0)
    latencies.sort()
    return Row(
        case="POST miss, N=256 demo (renders)",
        clients=clients,
        requests=len(latencies),
        seconds=elapsed,
        p50_ms=latencies[len(latencies) // 2] * 1e3,
        p99_ms=latencies[int(len(latencies) * 0.99)] * 1e3,
        note=f"CPU busy {busy:.0%} of {os.cpu_count()} cores",
    )


# -- the run ---------------------------------------------------------------------------------


def measure(quick: bool = False) -> list[Row]:
    seconds = 3.0 if quick else 10.0
    renders = 6 if quick else 20
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="cubeprobe-bench-") as tmp_s:
        tmp = Path(tmp_s)
        env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
        port = free_port()
        service_env = {
            **env,
            "CUBEPROBE_PORT": str(port),
            "CUBEPROBE_WORKERS": "2",
            "CUBEPROBE_DATA_DIR": str(tmp / "data"),
            "CUBEPROBE_LOG_LEVEL": "warning",
        }
        url = f"http://127.0.0.1:{port}"
        with process(
            [str(BIN / "cubeprobe"), "serve"], service_env, f"{url}/readyz", tmp / "service.log"
        ):
            first = httpx.post(f"{url}/cubemap", json=demo_request(), timeout=120)
            first.raise_for_status()
            data, location = first.content, first.headers["location"]
            row = _get_load(url, location, seconds, len(data))
            row.case = "GET stored 256 cross: cubeprobe"
            rows.append(row)
            rows.append(_miss_load(url, renders))

        static_dir = tmp / "static"
        static_dir.mkdir()
        tmp.chmod(0o755)  # nginx's workers drop to an unprivileged user when started as root
        (static_dir / "probe.png").write_bytes(data)
        sport = free_port()
        surl = f"http://127.0.0.1:{sport}"
        cmd = [sys.executable, "-c", _STATIC_SERVER, str(static_dir), str(sport)]
        with process(cmd, env, f"{surl}/static/probe.png", tmp / "static.log"):
            row = _get_load(surl, "/static/probe.png", seconds, len(data))
            row.case = "GET same bytes: Starlette StaticFiles"
            rows.append(row)

        nginx = shutil.which("nginx") or (
            "/usr/sbin/nginx" if Path("/usr/sbin/nginx").exists() else None
        )
        if nginx:
            nport = free_port()
            conf = tmp / "nginx.conf"
            conf.write_text(_NGINX_CONF.format(dir=tmp, port=nport, root=static_dir))
            nurl = f"http://127.0.0.1:{nport}"
            cmd = [nginx, "-c", str(conf), "-p", str(tmp)]
            with process(cmd, env, f"{nurl}/static/probe.png", tmp / "nginx.log", timeout=15):
                row = _get_load(nurl, "/static/probe.png", seconds, len(data))
                row.case = "GET same bytes: nginx"
                rows.append(row)
    return rows


def format_table(rows: list[Row]) -> str:
    baselines = [r for r in rows if r.case.startswith("GET same bytes")]
    service = next((r for r in rows if "cubeprobe" in r.case), None)
    lines = [
        f"{'case':<38} {'clients':>7} {'requests':>9} {'per s':>9} {'p50 ms':>8} "
        f"{'p99 ms':>8}  note",
        "-" * 100,
    ]
    for r in rows:
        note = r.note
        if r is service:
            note = ", ".join(f"{r.rate / b.rate:.2f}x {b.case.split(': ')[1]}" for b in baselines)
        lines.append(
            f"{r.case:<38} {r.clients:>7} {r.requests:>9} {r.rate:>9.1f} {r.p50_ms:>8.2f} "
            f"{r.p99_ms:>8.2f}  {note}"
        )
    if service:
        for b in baselines:
            ratio = service.rate / b.rate
            verdict = "meets" if ratio >= 0.5 else "misses"
            name = b.case.split(": ")[1]
            lines.append(
                f"hits: cubeprobe / {name} throughput = {ratio:.2f} ({verdict} the 0.5 goal)"
            )
    if not any("nginx" in r.case for r in rows):
        lines.append("nginx: not installed (Debian nginx-light), baseline is StaticFiles only")
    return "\n".join(lines)


def run(quick: bool = False) -> str:
    """Measure and return the table (the caller prints it)."""
    return format_table(measure(quick))


def rows_json(quick: bool = False) -> str:
    return json.dumps([vars(r) | {"rate": r.rate} for r in measure(quick)], indent=2)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
