"""What it must show, 1: round trip against a real uvicorn.

POST answers the same bytes as `cubeprobe render`; a second POST is a hit with the same ETag
and bytes; GET on Location answers them again; If-None-Match gives 304 without a render.
"""

from __future__ import annotations

import io
import json
import subprocess
import zipfile
from pathlib import Path

from renderer.cache_key import cache_key
from renderer.validate import validate_request

from .conftest import CUBEPROBE, LiveServer, unique_request

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
KTX2_MAGIC = bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])


def cli_render(tmp_path: Path, req: dict, suffix: str = ".png") -> bytes:
    src = tmp_path / "request.json"
    src.write_text(json.dumps(req))
    out = tmp_path / f"cli{suffix}"
    subprocess.run([CUBEPROBE, "render", str(src), "-o", str(out)], check=True, timeout=120)
    return out.read_bytes()


def test_round_trip_matches_cli_and_caches(server: LiveServer, tmp_path: Path) -> None:
    req = unique_request(size=64)
    expected = cli_render(tmp_path, req)
    key = cache_key(validate_request(req))
    renders_before = server.renders()
    with server.client() as http:
        first = http.post("/cubemap", json=req)
        assert first.status_code == 200, first.text
        assert first.headers["content-type"] == "image/png"
        assert first.headers["x-cache"] == "miss"
        assert first.headers["etag"] == f'"{key}"'
        assert first.headers["location"] == f"/cubemap/{key}.png"
        assert first.headers["cache-control"] == "public, max-age=31536000, immutable"
        disposition = first.headers["content-disposition"]
        assert disposition.startswith("inline; filename=") and disposition.endswith('.png"')
        assert key[:12] in disposition
        assert first.content == expected, "service bytes differ from `cubeprobe render`"
        assert server.renders() == renders_before + 1

        second = http.post("/cubemap", json=req)
        assert second.status_code == 200
        assert second.headers["x-cache"] == "hit"
        assert second.headers["etag"] == first.headers["etag"]
        assert second.content == expected

        stored = http.get(first.headers["location"])
        assert stored.status_code == 200
        assert stored.headers["content-type"] == "image/png"
        assert stored.headers["etag"] == first.headers["etag"]
        assert stored.content == expected

        revalidate = http.post(
            "/cubemap", json=req, headers={"If-None-Match": first.headers["etag"]}
        )
        assert revalidate.status_code == 304
        assert revalidate.content == b""
        assert revalidate.headers["etag"] == first.headers["etag"]
        assert (
            http.get(
                first.headers["location"], headers={"If-None-Match": first.headers["etag"]}
            ).status_code
            == 304
        )
        # Only the first POST rendered.
        assert server.renders() == renders_before + 1


def test_if_none_match_on_a_new_request_renders_nothing(server: LiveServer) -> None:
    req = unique_request()
    key = cache_key(validate_request(req))
    before = server.renders()
    with server.client() as http:
        r = http.post("/cubemap", json=req, headers={"If-None-Match": f'W/"x", "{key}"'})
        assert r.status_code == 304
        assert server.renders() == before
        # A stale tag does not match: this one renders.
        r = http.post("/cubemap", json=req, headers={"If-None-Match": '"0000"'})
        assert r.status_code == 200 and r.headers["x-cache"] == "miss"
    assert server.renders() == before + 1


def test_json_mode_answers_201_with_a_fetchable_url(server: LiveServer) -> None:
    req = unique_request(size=48, seam="none")
    with server.client() as http:
        r = http.post("/cubemap", json=req, headers={"Accept": "application/json"})
        assert r.status_code == 201, r.text
        info = r.json()
        key = cache_key(validate_request(req))
        assert info["key"] == key
        assert info["url"] == f"/cubemap/{key}.png" == r.headers["location"]
        assert info["content_type"] == "image/png"
        assert info["size"] == 48 and info["seam"] == "none" and info["cache"] == "miss"
        assert info["render_ms"] > 0
        body = http.get(info["url"])
        assert body.status_code == 200 and len(body.content) == info["bytes"]
        assert body.content.startswith(PNG_MAGIC)
        again = http.post("/cubemap", json=req, headers={"Accept": "application/json"})
        assert again.json()["cache"] == "hit"
        # Explicitly preferring the image gets the image.
        pref = http.post(
            "/cubemap", json=req, headers={"Accept": "image/png, application/json;q=0.5"}
        )
        assert pref.status_code == 200 and pref.content == body.content


def test_ktx2_and_faces_zip_media_types(server: LiveServer, tmp_path: Path) -> None:
    with server.client() as http:
        ktx = http.post("/cubemap", json=unique_request(format="ktx2", mipmaps=True))
        assert ktx.status_code == 200, ktx.text
        assert ktx.headers["content-type"] == "image/ktx2"
        assert ktx.headers["location"].endswith(".ktx2")
        assert ktx.content.startswith(KTX2_MAGIC)
        assert 'ktx2"' in ktx.headers["content-disposition"]

        faces_req = unique_request(layout="faces")
        faces = http.post("/cubemap", json=faces_req)
        assert faces.status_code == 200
        assert faces.headers["content-type"] == "application/zip"
        assert faces.headers["location"].endswith(".zip")
        names = zipfile.ZipFile(io.BytesIO(faces.content)).namelist()
        assert names == ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]
        assert faces.content == cli_render(tmp_path, faces_req, ".zip")
        # The stored file is found only under its own extension.
        key = faces.headers["etag"].strip('"')
        assert http.get(f"/cubemap/{key}.png").status_code == 404


def test_dds_media_type_cli_bytes_and_reads(server: LiveServer, tmp_path: Path) -> None:
    req = unique_request(format="dds", mipmaps=True, size=16)
    with server.client() as http:
        dds = http.post("/cubemap", json=req)
        assert dds.status_code == 200, dds.text
        assert dds.headers["content-type"] == "image/vnd-ms.dds"
        assert dds.headers["location"].endswith(".dds")
        assert "rgba8-mips" in dds.headers["content-disposition"]
        assert dds.content.startswith(b"DDS |\0\0\0")  # magic, then dwSize 124
        assert dds.content == cli_render(tmp_path, req, ".dds")
        again = http.get(dds.headers["location"])  # the memory tier's fast path
        ranged = http.get(dds.headers["location"], headers={"Range": "bytes=0-3"})  # routed
        assert again.content == dds.content and again.headers["content-type"] == "image/vnd-ms.dds"
        assert ranged.status_code == 206 and ranged.content == b"DDS "


def test_ranges_and_head(server: LiveServer) -> None:
    with server.client() as http:
        full = http.post("/cubemap", json=unique_request(size=64))
        loc, size = full.headers["location"], len(full.content)
        part = http.get(loc, headers={"Range": "bytes=0-99"})
        assert part.status_code == 206
        assert part.content == full.content[:100]
        assert part.headers["content-range"] == f"bytes 0-99/{size}"
        tail = http.get(loc, headers={"Range": "bytes=-10"})
        assert tail.status_code == 206 and tail.content == full.content[-10:]
        middle = http.get(loc, headers={"Range": f"bytes={size - 5}-"})
        assert middle.content == full.content[-5:]
        # A stale If-Range sends the whole file.
        stale = http.get(loc, headers={"Range": "bytes=0-9", "If-Range": '"other"'})
        assert stale.status_code == 200 and stale.content == full.content
        outside = http.get(loc, headers={"Range": f"bytes={size + 10}-"})
        assert outside.status_code == 416
        assert outside.headers["content-type"] == "application/problem+json"
        assert outside.headers["content-range"] == f"bytes */{size}"
        head = http.head(loc)
        assert head.status_code == 200 and head.content == b""
        assert int(head.headers["content-length"]) == size
        assert head.headers["etag"] == full.headers["etag"]


def test_unknown_key_is_a_404_problem(server: LiveServer) -> None:
    with server.client() as http:
        r = http.get("/cubemap/" + "0" * 64 + ".png")
    assert r.status_code == 404
    assert r.headers["content-type"] == "application/problem+json"
    problem = r.json()
    assert problem["status"] == 404 and problem["type"].endswith("not-found")
    assert "evicted" in problem["detail"]


def test_fast_and_routed_reads_answer_alike(server: LiveServer) -> None:
    # A plain GET of an in-memory result takes app/http/fast_reads.py; a conditional one with a
    # stale tag goes through the FastAPI route. Both must send the same answer.
    with server.client() as http:
        loc = http.post("/cubemap", json=unique_request()).headers["location"]
        requests_before = server.metric(
            "cubeprobe_http_requests_total", route="/cubemap/{key}.{ext}", status="200"
        )
        fast_before = server.metric("cubeprobe_fast_reads_total")
        fast = http.get(loc)
        assert server.metric("cubeprobe_fast_reads_total") == fast_before + 1  # it was taken
        routed = http.get(loc, headers={"If-None-Match": '"stale"'})
        assert server.metric("cubeprobe_fast_reads_total") == fast_before + 1  # it was not
        for method in ("GET", "HEAD"):
            assert http.request(method, loc).status_code == 200
        assert server.metric("cubeprobe_fast_reads_total") == fast_before + 3
    assert fast.status_code == routed.status_code == 200
    assert fast.content == routed.content
    drop = {"date"}
    assert {k: v for k, v in fast.headers.items() if k not in drop} == {
        k: v for k, v in routed.headers.items() if k not in drop
    }
    after = server.metric(
        "cubeprobe_http_requests_total", route="/cubemap/{key}.{ext}", status="200"
    )
    assert after == requests_before + 4  # both paths are counted under the route template
