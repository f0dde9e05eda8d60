"""Issue 13, items 5 and 6, against a real uvicorn on loopback: a slow-drip body gets a 408,
a crowd of half-open connections is cut off by the head deadline while /healthz stays fast,
the body budget answers 503 + Retry-After before reading, and big bodies (validated in
another process) still render and fail exactly like small ones. Every loop is bounded."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from tests.waiting import wait_until

from .conftest import LiveServer, run_server, unique_request

MiB = 1 << 20
BODY_TIMEOUT_S = 2.0
HEADER_TIMEOUT_S = 1.0


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    settings = {
        "body_timeout_s": BODY_TIMEOUT_S,
        "header_timeout_s": HEADER_TIMEOUT_S,
        "max_body_bytes": 4 * MiB,
        "max_inflight_body_bytes": 6 * MiB,
        "retry_after_s": 3,
    }
    with run_server(tmp_path_factory.mktemp("slow"), **settings) as server:
        yield server


def _connect(live: LiveServer) -> socket.socket:
    host, port = live.url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=10)
    return sock


def _head(length: int, expect: str = "") -> bytes:
    return (
        f"POST /cubemap HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        f"{expect}Content-Length: {length}\r\n\r\n"
    ).encode()


def _read_response(sock: socket.socket, timeout: float) -> bytes:
    """Everything the server sends until it closes the connection (or `timeout`)."""
    sock.settimeout(timeout)
    data = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            chunk = sock.recv(65536)
        except (TimeoutError, ConnectionResetError):
            break
        if not chunk:
            break
        data += chunk
    return data


def _healthz_ms(live: LiveServer, n: int = 10) -> list[float]:
    out = []
    with httpx.Client(base_url=live.url, timeout=10) as http:
        for _ in range(n):
            t = time.perf_counter()
            assert http.get("/healthz").status_code == 200
            out.append((time.perf_counter() - t) * 1e3)
    return out


def test_a_slow_drip_body_gets_408_at_the_deadline(live: LiveServer) -> None:
    """One byte every 0.2 s (the input) of a 1000-byte body: the 408 comes at the body
    deadline, long before the body could be complete, and not before the deadline."""
    length, head = 1000, b'{"size": '
    sock = _connect(live)
    try:
        sock.sendall(_head(length) + head)
        started = time.monotonic()
        sent, answer = len(head), b""
        sock.settimeout(0.2)  # the drip's pace
        while sent < length - 1 and not answer:  # the body never completes
            try:
                sock.sendall(b" ")
                sent += 1
                answer += sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:  # closed by the server after its answer
                break
        elapsed = time.monotonic() - started
        answer += _read_response(sock, 30)
    finally:
        sock.close()
    head_bytes, _, body = answer.partition(b"\r\n\r\n")
    assert head_bytes.startswith(b"HTTP/1.1 408"), answer[:300]
    assert b"application/problem+json" in head_bytes
    assert b"connection: close" in head_bytes.lower()
    assert json.loads(body)["type"] == "urn:cubeprobe:problem:body-timeout"
    assert elapsed > BODY_TIMEOUT_S - 0.5  # not before the deadline
    assert sent < length - 1  # at it: the body was far from complete


def test_half_open_connections_are_cut_off_and_healthz_stays_fast(live: LiveServer) -> None:
    crowd = [_connect(live) for _ in range(100)]
    try:
        for i, sock in enumerate(crowd):  # half the heads: no blank line, some no header at all
            sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n" if i % 2 else b"GET /hea")
        during = _healthz_ms(live)
        assert max(during) < 500, during  # loopback on a shared 2-core box: generous
        # All of them are closed by the server once the head deadline has passed.
        deadline = time.monotonic() + HEADER_TIMEOUT_S + 5
        for sock in crowd:
            sock.settimeout(max(0.1, deadline - time.monotonic()))
            assert sock.recv(1024) == b""  # EOF, not a timeout
    finally:
        for sock in crowd:
            sock.close()
    assert max(_healthz_ms(live)) < 500


def test_the_body_budget_answers_503_before_reading(live: LiveServer) -> None:
    first = _connect(live)
    try:
        # Holds 4 of the 6 MiB while it is read. The server reserves a body's length before
        # it reads it, so its "100 Continue" (sent at the first read) says the 4 MiB are held.
        first.sendall(_head(4 * MiB, "Expect: 100-continue\r\n") + b"{")
        first.settimeout(60)
        assert first.recv(64).startswith(b"HTTP/1.1 100 Continue")
        second = _connect(live)
        try:
            second.sendall(_head(3 * MiB))
            answer = _read_response(second, 5)
        finally:
            second.close()
        head, _, body = answer.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 503"), answer[:300]
        assert b"retry-after: 3" in head.lower()
        assert json.loads(body)["type"] == "urn:cubeprobe:problem:server-busy"
        # A small body still fits beside the first one.
        ok = httpx.post(f"{live.url}/cubemap", json=unique_request(size=8), timeout=30)
        assert ok.status_code == 200
    finally:
        first.close()

    # Once the first connection is gone its bytes are given back: 3 MiB fits again (the
    # server notices the closed connection in its own time: 503 until then).
    def fits() -> httpx.Response | None:
        answer = httpx.post(
            f"{live.url}/cubemap",
            content=b"{" + b" " * (3 * MiB) + b"}",
            headers={"Content-Type": "application/json"},
            timeout=60,
        )
        assert answer.status_code in (200, 503), answer.text[:300]
        return answer if answer.status_code == 200 else None

    wait_until(fits, what="the closed connection's 4 MiB given back", interval=0.1)


def _mesh(triangles: int, **mesh: Any) -> dict[str, Any]:
    positions = [[float(i // 2) * 0.01, float(i % 2) * 0.01, -5.0] for i in range(triangles + 2)]
    indices = [[i, i + 1, i + 2] for i in range(triangles)]
    obj = {"type": "mesh", "positions": positions, "indices": indices, **mesh}
    return {"size": 8, "exposure": 1.2345, "scene": {"objects": [obj]}}


def test_big_bodies_render_and_fail_like_small_ones(live: LiveServer) -> None:
    with httpx.Client(base_url=live.url, timeout=120) as http:
        big = _mesh(12_000)
        text = json.dumps(big)
        assert len(text) > 300 * 1024  # past the inline limit: validated in a process
        rendered = http.post("/cubemap", content=text, headers={"Content-Type": "application/json"})
        assert rendered.status_code == 200, rendered.text[:300]
        # The same request, small enough to be validated inline, has the same key.
        assert rendered.headers["etag"] == http.post("/cubemap", json=big).headers["etag"]
        bad = _mesh(12_000)
        bad["scene"]["objects"][0]["indices"][7][1] = 10**6
        problem = http.post("/cubemap", json=bad).json()
        assert problem["type"] == "urn:cubeprobe:problem:invalid-request"
        assert problem["errors"][0]["field"] == "scene.objects[0].indices[7][1]"
        broken = http.post(
            "/cubemap", content=text[:-1], headers={"Content-Type": "application/json"}
        )
        assert broken.status_code == 400 and broken.json()["type"].endswith("malformed-json")


def test_big_batch_bodies_are_expanded_in_a_process_like_small_ones(live: LiveServer) -> None:
    headers = {"Content-Type": "application/json"}
    body = {
        "scene": {"objects": [{"type": "sphere", "center": [0, 0, -3]}]},
        "defaults": {"size": 8, "exposure": 1.5},
        "probes": [{"position": [0, 0, 0], "name": "a"}, {"position": [1, 0, 0]}],
    }
    text = json.dumps(body)
    padded = text[:-1] + " " * (300 * 1024) + "}"  # the same batch, past the inline limit
    with httpx.Client(base_url=live.url, timeout=60) as http:
        keys = []
        for sent in (text, padded):
            created = http.post("/batches", content=sent, headers=headers)
            assert created.status_code == 202, created.text
            items = http.get(created.json()["status_url"]).json()["items"]
            keys.append([(i["name"], i["key"]) for i in items])
        assert keys[0] == keys[1]
        bad = json.dumps({**body, "probes": [{"position": [0, 0, 0]}, {"position": [0, 0]}]})
        problem = http.post("/batches", content=bad + " " * (300 * 1024), headers=headers).json()
        assert problem["type"].endswith("invalid-request")
        assert problem["errors"][0]["field"].startswith("probes[1].position"), problem
        broken = http.post("/batches", content=padded[:-1], headers=headers)
        assert broken.status_code == 400 and broken.json()["type"].endswith("malformed-json")
        huge = json.dumps({**body, "defaults": {"size": 64, "format": "ktx2", "pixel": "rgba16f"}})
        too_large = http.post("/batches", content=huge + " " * (300 * 1024), headers=headers)
        assert too_large.status_code in (202, 422)  # whichever the output limits say ...
        small = http.post("/batches", content=huge, headers=headers)
        assert small.status_code == too_large.status_code  # ... the same on both paths


def test_an_oversized_head_gets_431_and_is_closed(live: LiveServer) -> None:
    sock = _connect(live)
    try:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        for i in range(40):  # 40 x 2 KiB headers: past the 64 KiB default
            sock.sendall(f"X-Filler-{i}: {'a' * 2048}\r\n".encode())
        answer = _read_response(sock, 5)
    except OSError:  # the server may close while we still send
        answer = _read_response(sock, 5)
    finally:
        sock.close()
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 431"), answer[:200]
    assert json.loads(body)["type"] == "urn:cubeprobe:problem:headers-too-large"
    assert max(_healthz_ms(live, 3)) < 500


def _exchange(live: LiveServer, raw: bytes) -> tuple[bytes, dict[str, Any], float]:
    """Send `raw`, read until the server closes: (status line and headers, body, seconds)."""
    sock = _connect(live)
    try:
        started = time.monotonic()
        sock.sendall(raw)
        answer = _read_response(sock, 20)  # ends at the server's close, not the timeout
        elapsed = time.monotonic() - started
    finally:
        sock.close()
    head, _, body = answer.partition(b"\r\n\r\n")
    assert body, answer[:300]
    return head.lower(), json.loads(body), elapsed


DECLARED = 600 * MiB
ROUTES = [  # route, media type, the type of its 413
    ("/cubemap", "application/json", "body-too-large"),
    ("/batches", "application/json", "body-too-large"),
    ("/scenes", "model/gltf-binary", "scene-too-large"),
    ("/images", "image/png", "image-too-large"),
]


@pytest.mark.parametrize(("route", "media", "slug"), ROUTES)
def test_a_declared_length_past_the_limit_is_refused_from_the_header(
    live: LiveServer, route: str, media: str, slug: str
) -> None:
    head, body, _ = _exchange(
        live,
        f"POST {route} HTTP/1.1\r\nHost: x\r\nContent-Type: {media}\r\n"
        f"Content-Length: {DECLARED}\r\n\r\n".encode(),  # and no body at all
    )
    # 413 at once, not the 408 of the body deadline: nothing of the body was sent.
    assert head.startswith(b"http/1.1 413"), (head, body)
    assert b"application/problem+json" in head and b"connection: close" in head
    assert body["type"] == f"urn:cubeprobe:problem:{slug}"


def test_a_refused_body_is_read_and_dropped_after_the_answer(live: LiveServer) -> None:
    """The lingering close: after a 413 sent from the header the server shuts its side and
    goes on reading what the client still sends, so a client busy sending its body is not
    reset (a reset can destroy the answer before the client has read it)."""
    sock = _connect(live)
    try:
        sock.sendall(_head(5 * MiB))
        answer = _read_response(sock, 10)  # the answer, then the server's EOF
        assert answer.startswith(b"HTTP/1.1 413"), answer[:300]
        for _ in range(32):  # 2 MiB of the refused body, sent after the EOF: not reset
            sock.sendall(b" " * (64 << 10))
    finally:
        sock.close()
    head, _, body = answer.partition(b"\r\n\r\n")
    assert b"connection: close" in head.lower()
    assert json.loads(body)["type"] == "urn:cubeprobe:problem:body-too-large"


FRAMING = {
    "bad chunk size": b"Transfer-Encoding: chunked\r\n\r\nzz\r\n{}\r\n0\r\n\r\n",
    "negative length": b"Content-Length: -5\r\n\r\n{}",
    "length and chunked": (
        b"Content-Length: 2\r\nTransfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n"
    ),
}


@pytest.mark.parametrize("case", sorted(FRAMING))
def test_malformed_framing_gets_problem_json_and_a_close(live: LiveServer, case: str) -> None:
    head, body, _ = _exchange(
        live,
        b"POST /cubemap HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" + FRAMING[case],
    )
    assert head.startswith(b"http/1.1 400"), (head, body)
    assert b"content-type: application/problem+json" in head and b"connection: close" in head
    assert body["type"] == "urn:cubeprobe:problem:malformed-request"
    assert body["status"] == 400 and "framing" in body["detail"]
    assert max(_healthz_ms(live, 3)) < 500
