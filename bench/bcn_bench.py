"""Block-compressed probes (issue 24): quality, seams, size and encode cost of `bc7` and
`bc6h` against the `rgba16f` render of the same request, with mips.

Scenes: the direction sky, the lit OpenAPI example, DamagedHelmet (../shared/gltf) seen
from beside it, and a synthetic HDR equirect image (a gradient sky with a sun of 8.0) as
the background. Each DDS is decoded by Pillow's DDS plugin (tests/test_bcn.py's slicer);
the reference is the rgba16f DDS of the same request.

- PSNR: 10 log10(1 / MSE) over R, G, B. `bc7`: on sRGB values (the decoded sRGB against
  the rgba16f texels clamped to [0, 1] and sRGB-encoded in floats); `bc6h`: on linear
  values clamped to [0, 1], what Pillow's 8-bit BC6H decode returns (no float BC6H decoder
  is packaged; its 8-bit linear steps would dominate an sRGB comparison in the darks).
  Per level: 0 (N) and the smallest level of 4 texels or more; `min>=4` over levels >= 4.
- edge: the largest spread, in 1/255 steps of the decoded values, over every group of
  texels that share one direction (the 12 edges and 8 corners), worst level >= 4; 0 in the
  sources.
- MB: the file against the rgba16f DDS. enc/render: the request's `encode_ms` (block
  compression and container) over its `render_ms` (the render of the source texels).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from renderer.pipeline import render_request
from renderer.request.examples import LIGHTS_EXAMPLE, OBJECTS_EXAMPLE
from renderer.validate import validate_request
from tests.test_bcn import dds_surfaces, decoded, edge_mismatch, psnr
from tests.test_dds import levels_of, parse_dds

HELMET = Path(__file__).resolve().parents[1] / ".." / "shared" / "gltf" / "DamagedHelmet"
SIZES = (256, 1024)


class _Files:
    """A SceneSource / ImageSource over bytes held here, keyed by their SHA-256."""

    def __init__(self, *blobs: bytes) -> None:
        self.blobs = {hashlib.sha256(b).hexdigest(): b for b in blobs}

    def read(self, key: str) -> bytes:
        return self.blobs[key]


def hdr_image() -> bytes:
    """A 256 x 128 equirect: a blue-to-white gradient sky, a dark ground, a sun of 8.0."""
    h, w = 128, 256
    v = (np.arange(h) + 0.5) / h
    u = (np.arange(w) + 0.5) / w
    img = np.zeros((h, w, 3), np.float32)
    sky = v[:, None] < 0.5
    t = np.broadcast_to((0.5 - v[:, None]) * 2, (h, w))
    img[..., 0] = np.where(sky, 0.3 + 0.5 * (1 - t), 0.05)
    img[..., 1] = np.where(sky, 0.5 + 0.4 * (1 - t), 0.04)
    img[..., 2] = np.where(sky, 0.9, 0.03)
    sun = (u[None, :] - 0.3) ** 2 + (v[:, None] - 0.25) ** 2 < 0.02**2
    img[sun] = 8.0
    ok, buf = cv2.imencode(".hdr", img[..., ::-1].copy())  # OpenCV writes BGR
    assert ok
    return bytes(buf)


def scenes() -> list[tuple[str, dict[str, Any], _Files | None]]:
    image = hdr_image()
    out: list[tuple[str, dict[str, Any], _Files | None]] = [
        ("sky", {"scene": {"background": {"type": "direction"}}}, None),
        ("lit", {"scene": {"background": {"type": "color", "color": [0.5, 0.7, 1.0]},
                           "lights": LIGHTS_EXAMPLE, "objects": OBJECTS_EXAMPLE}}, None),
        ("hdr-image", {"scene": {"background": {"type": "image",
                                                "image": hashlib.sha256(image).hexdigest()}}},
         _Files(image)),
    ]  # fmt: skip
    if (HELMET / "DamagedHelmet.glb").is_file():
        glb = (HELMET / "DamagedHelmet.glb").read_bytes()
        fields = {"position": [0.0, 0.0, 2.5], "scene": {
            "gltf": hashlib.sha256(glb).hexdigest(),
            "background": {"type": "color", "color": [0.4, 0.5, 0.7]},
            "ambient": [0.2, 0.2, 0.2],
            "lights": [{"type": "directional", "direction": [-0.3, -1.0, -0.2]}]}}  # fmt: skip
        out.append(("helmet", fields, _Files(glb)))
    return out


def srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def measure(fields: dict[str, Any], files: _Files | None, size: int) -> list[str]:
    def req(pixel: str) -> Any:
        r = validate_request({**fields, "size": size, "format": "dds", "pixel": pixel,
                              "mipmaps": True})  # fmt: skip
        return render_request(r, scenes=files, images=files)

    src = req("rgba16f")
    ref = [lv[..., :3].astype(np.float64) for lv in levels_of(parse_dds(src.data))]
    rows = []
    for pixel in ("bc7", "bc6h"):
        out = req(pixel)
        got = decoded(dds_surfaces(out.data, pixel), size, pixel)
        want = [srgb(r) if pixel == "bc7" else np.clip(r, 0, 1) for r in ref]
        big = [i for i, lv in enumerate(got) if lv.shape[1] >= 4]
        scores = [psnr(got[i], want[i]) for i in big]
        edge = max(edge_mismatch(got[i]) for i in big) * 255
        small = got[big[-1]].shape[1]
        rows.append(
            f"{size:>5} {pixel:>5} {scores[0]:>8.1f} {scores[-1]:>6.1f} ({small}) "
            f"{min(scores):>8.1f} {edge:>5.0f} {len(out.data) / 1e6:>6.2f} "
            f"{len(src.data) / 1e6:>6.2f} {out.render_ms:>9.0f} {out.encode_ms:>7.0f} "
            f"{out.encode_ms / max(out.render_ms, 1e-6):>10.2f}"
        )
    return rows


def run(quick: bool = False, sizes: tuple[int, ...] = SIZES) -> str:
    sizes = sizes[:1] if quick else sizes
    head = (f"{'scene':>9} {'N':>5} {'pixel':>5} {'PSNR N':>8} {'small (n)':>10} "
            f"{'min>=4':>8} {'edge':>5} {'MB':>6} {'16f MB':>6} {'render ms':>9} "
            f"{'enc ms':>7} {'enc/render':>10}")  # fmt: skip
    lines = [head]
    for name, fields, files in scenes():
        for size in sizes:
            lines += [f"{name:>9} {row}" for row in measure(fields, files, size)]
    if not (HELMET / "DamagedHelmet.glb").is_file():
        lines.append("(no ../shared/gltf/DamagedHelmet: its rows are missing)")
    return "\n".join(lines)
