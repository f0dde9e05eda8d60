"""GET /brdf-lut against quadrature written here (midpoint rule over the half-vector
hemisphere), read back with a PNG decoder written here and with ktx-parse."""

from __future__ import annotations

import base64
import math
import struct
import zlib

import numpy as np
import pytest

from tests.readers import ktx_parse
from tests.service.conftest import LiveServer, server  # noqa: F401


def dfg_quadrature(n_dot_v: float, roughness: float, points: int = 1500) -> tuple[float, float]:
    """A and B: integral over h of D V (n.l) (1 - Fc or Fc) 4 (v.h) dh, V height-correlated
    Smith, Fc = (1 - v.h)^5; theta_h on a grid dense near 0 where D peaks."""
    a2 = roughness**4
    s = (np.arange(points) + 0.5) / points
    th = 0.5 * math.pi * s**3
    dth = 0.5 * math.pi * 3 * s**2 / points
    ph = (np.arange(2 * 180) + 0.5) / 360 * 2 * math.pi
    th, ph = np.meshgrid(th, ph, indexing="ij")
    dth = np.broadcast_to(dth[:, None], th.shape)
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    v = np.array([math.sqrt(1 - n_dot_v**2), 0.0, n_dot_v])
    vh = h @ v
    nl = 2 * vh * h[..., 2] - n_dot_v
    ok = (nl > 0) & (vh > 0)
    nl = np.where(ok, nl, 0.0)
    d = a2 / (math.pi * (h[..., 2] ** 2 * (a2 - 1) + 1) ** 2)
    vis = 0.5 / (
        nl * np.sqrt(n_dot_v**2 * (1 - a2) + a2) + n_dot_v * np.sqrt(nl**2 * (1 - a2) + a2)
    )
    f = np.where(ok, d * vis * nl * 4 * vh, 0.0) * np.sin(th) * dth * (2 * math.pi / 360)
    fc = (1 - np.clip(vh, 0, 1)) ** 5
    return float((f * (1 - fc)).sum()), float((f * fc).sum())


def read_png16(data: bytes) -> np.ndarray:
    """Minimal 16-bit RGB PNG decoder (all five filters), independent of pypng."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert (depth, colour) == (16, 2)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, bpp, stride = zlib.decompress(idat), 6, w * 6
    rows, prev = [], bytearray(stride)
    for r in range(h):
        kind, line = (
            raw[r * (stride + 1)],
            bytearray(raw[r * (stride + 1) + 1 : (r + 1) * (stride + 1)]),
        )
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            pred = [0, a, b, (a + b) // 2, _paeth(a, b, c)][kind]
            line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return np.frombuffer(b"".join(rows), dtype=">u2").reshape(h, w, 3)


def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def test_png_and_ktx2_against_quadrature(server: LiveServer) -> None:  # noqa: F811
    size = 32
    with server.client() as http:
        first = http.get("/brdf-lut", params={"size": size})
        again = http.get("/brdf-lut", params={"size": size})
        ktx = http.get("/brdf-lut", params={"size": size, "format": "ktx2"})
        revalidate = http.get(
            "/brdf-lut", params={"size": size}, headers={"If-None-Match": first.headers["etag"]}
        )
    assert first.status_code == 200 and first.headers["content-type"] == "image/png"
    assert first.headers["x-cache"] == "miss" and again.headers["x-cache"] == "hit"
    assert again.content == first.content and revalidate.status_code == 304
    table = read_png16(first.content).astype(np.float64) / 65535.0
    assert np.all(table[..., 2] == 0)

    info = ktx_parse(ktx.content)
    assert (info["vkFormat"], info["faceCount"], info["levelCount"]) == (83, 1, 1)
    assert (info["pixelWidth"], info["pixelHeight"]) == (size, size)
    half = np.frombuffer(base64.b64decode(info["levels"][0]["data"]), dtype="<f2")
    half = half.reshape(size, size, 2).astype(np.float64)
    assert np.abs(half - table[..., :2]).max() < 1e-3

    worst = 0.0
    for j in range(1, size, 3):  # rows: roughness (j + 0.5) / S from the top
        for i in range(0, size, 3):  # columns: NdotV
            a, b = dfg_quadrature((i + 0.5) / size, (j + 0.5) / size)
            worst = max(worst, abs(table[j, i, 0] - a), abs(table[j, i, 1] - b))
    assert worst < 2e-3, worst
    # Known limits: smooth and head-on reflects everything (A + B = 1 at F0 = 1).
    assert table[1, -1, 0] + table[1, -1, 1] == pytest.approx(1.0, abs=0.01)


def test_bad_parameters_are_named(server: LiveServer) -> None:  # noqa: F811
    with server.client() as http:
        big = http.get("/brdf-lut", params={"size": 4096})
        odd = http.get("/brdf-lut", params={"size": 48})
        fmt = http.get("/brdf-lut", params={"format": "exr"})
    for response, field in ((big, "size"), (odd, "size"), (fmt, "format")):
        assert response.status_code == 422
        assert response.headers["content-type"] == "application/problem+json"
        assert field in response.text
