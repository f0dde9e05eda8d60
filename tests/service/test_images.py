"""POST /images and image backgrounds over HTTP (in-process app, real worker).

References are computed here in numpy from the README's conventions (tests/analytic.py:
face table, equirect mapping), never imported from renderer: an equirect of the direction
sky built texel by texel, uploaded as .hdr / .exr / 16-bit PNG, must render as the direction
sky; our own equirect and cross/strip outputs fed back must reproduce the probe."""

from __future__ import annotations

import hashlib
import io
import struct
import zlib
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
import OpenEXR
import pytest

from tests.analytic import direction_sky, equirect_directions, srgb8, texel_directions
from tests.readers import faces_from_image, png_pixels
from tests.service.conftest import AsgiClient, asgi_app
from tests.waiting import wait_until

MAX_IMAGE_BYTES = 1 << 20
MAX_IMAGE_PIXELS = 512 * 256
TYPES = {"hdr": "image/vnd.radiance", "exr": "image/x-exr", "png": "image/png"}


@pytest.fixture(scope="module")
def http(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    settings = {"max_image_bytes": MAX_IMAGE_BYTES, "max_image_pixels": MAX_IMAGE_PIXELS}
    with asgi_app(tmp_path_factory.mktemp("images"), workers=1, **settings) as (_, client):
        yield client


# --- files, written with OpenCV / the OpenEXR package (independent of our readers) ---------


def hdr_file(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".hdr", np.ascontiguousarray(rgb[..., ::-1], dtype=np.float32))
    assert ok
    return buf.tobytes()


def exr_file(rgb: np.ndarray) -> bytes:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    channels = {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}
    out = io.BytesIO()
    with OpenEXR.File(header, channels) as f:
        f.write(out)
    return out.getvalue()


def srgb16(linear: np.ndarray) -> np.ndarray:
    v = np.clip(linear, 0.0, 1.0)
    enc = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(enc * 65535.0 + 0.5).astype(np.uint16)


def png16_file(linear: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", srgb16(linear)[..., ::-1])
    assert ok
    return buf.tobytes()


def png_chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def direction_equirect(h: int) -> np.ndarray:
    """0.5 + 0.5 d at every pixel centre of a 2h x h equirect (the README's mapping)."""
    return (0.5 + 0.5 * equirect_directions(2 * h, h)).astype(np.float32)


# --- HTTP helpers -----------------------------------------------------------------------------


def upload(http: AsgiClient, data: bytes, fmt: str) -> dict[str, Any]:
    r = http.post("/images", content=data, headers={"Content-Type": TYPES[fmt]})
    assert r.status_code in (200, 201), r.text
    return dict(r.json())


def render(http: AsgiClient, size: int, background: dict[str, Any], **fields: Any) -> bytes:
    body = {"size": size, "scene": {"background": background}, **fields}
    r = http.post("/cubemap", json=body)
    assert r.status_code == 200, r.text
    return r.content


def cross_faces(data: bytes) -> np.ndarray:
    return faces_from_image(png_pixels(data), "cross-horizontal")[..., :3].astype(np.int64)


def image_probe(http: AsgiClient, image_id: str, size: int, **bg: Any) -> np.ndarray:
    seam = bg.pop("output_seam", "fov")
    background = {"type": "image", "image": image_id, **bg}
    return cross_faces(render(http, size, background, seam=seam))


def problem(r: Any, status: int, field: str | None = None) -> dict[str, Any]:
    assert r.status_code == status, (r.status_code, r.text)
    assert r.headers["content-type"].startswith("application/problem+json"), r.headers
    body = dict(r.json())
    if field is not None:
        assert [e["field"] for e in body["errors"]] == [field], body
    return body


# --- the mapping, against references computed here --------------------------------------------


@pytest.mark.parametrize("fmt", ["exr", "png", "hdr"])
def test_equirect_of_the_direction_sky_renders_as_the_direction_sky(
    http: AsgiClient, fmt: str
) -> None:
    """The equirect mapping written out in numpy (tests/analytic.py, not renderer): a wrong
    sign or offset in the sky pass's lookup moves colours and fails at many texels."""
    n, h = 16, 64
    eq = direction_equirect(h)
    data = {"exr": exr_file, "hdr": hdr_file, "png": png16_file}[fmt](eq)
    info = upload(http, data, fmt)
    shape = (info["format"], info["layout"], info["width"], info["height"])
    assert shape == (fmt, "equirect", 2 * h, h)
    assert info["transfer"] == ("srgb" if fmt == "png" else "linear")
    got = image_probe(http, info["id"], n)
    want = srgb8(direction_sky(n, "fov"))
    # RGBE keeps 8 mantissa bits under one exponent per pixel (steps of 1/256 of its largest
    # channel, which sRGB magnifies at the dark end): .hdr is compared in linear light, to
    # that step plus one output step.
    if fmt == "hdr":
        lin = ((got / 255.0 + 0.055) / 1.055) ** 2.4
        assert np.abs(lin - direction_sky(n, "fov")).max() < 0.01
    else:
        assert np.abs(got - want).max() <= 1


@pytest.mark.parametrize("bg", [{"type": "direction"}, {"type": "gradient"}])
def test_our_equirect_output_fed_back_reproduces_the_probe(
    http: AsgiClient, bg: dict[str, Any]
) -> None:
    """POST /cubemap layout equirect -> POST /images -> the image background gives back the
    probe within 1 step at every texel. The equirect is rendered at 4N, where its pixels are
    as dense as the cube's texels at the equator (README "Image backgrounds")."""
    n = 16
    equirect = render(http, 4 * n, bg, layout="equirect")
    info = upload(http, equirect, "png")
    assert (info["layout"], info["width"], info["height"]) == ("equirect", 8 * n, 4 * n)
    original = cross_faces(render(http, n, bg))
    assert np.abs(image_probe(http, info["id"], n) - original).max() <= 1


@pytest.mark.parametrize(
    "layout", ["cross-horizontal", "cross-vertical", "strip-horizontal", "strip-vertical"]
)
@pytest.mark.parametrize("seam", ["fov", "none"])
def test_cross_and_strip_images_are_detected_and_oriented(
    http: AsgiClient, layout: str, seam: str
) -> None:
    """Our own layouts fed back at the same size and seam give the same texels (the lookup
    correction lands each direction on the texel that holds it), and those are the direction
    sky's (so a face flipped by both the writer and the reader would still fail)."""
    n = 8
    image = render(http, n, {"type": "direction"}, layout=layout, seam=seam)
    info = upload(http, image, "png")
    assert (info["layout"], info["face_size"]) == (layout, n)
    got = image_probe(http, info["id"], n, seam=seam, output_seam=seam)
    assert np.abs(got - srgb8(direction_sky(n, seam))).max() <= 1


def test_rotation_and_intensity(http: AsgiClient) -> None:
    """rotation 90 about +Y: what the image shows at +X is seen at -Z; the probe at d shows the
    image at R(-90) d. intensity scales the radiance in linear light."""
    n = 16
    info = upload(http, exr_file(direction_equirect(64)), "exr")
    d = texel_directions(n, "fov")
    a = np.radians(90.0)
    # Rotating back by 90 degrees about +Y: (x, y, z) -> (x cos a - z sin a, y, x sin a + z cos a).
    back = np.stack(
        [d[..., 0] * np.cos(a) - d[..., 2] * np.sin(a), d[..., 1],
         d[..., 0] * np.sin(a) + d[..., 2] * np.cos(a)], axis=-1,
    )  # fmt: skip
    rotated = image_probe(http, info["id"], n, rotation=90)
    assert np.abs(rotated - srgb8(0.5 + 0.5 * back)).max() <= 1
    centre = rotated[5, n // 2 - 1 : n // 2 + 1, n // 2 - 1 : n // 2 + 1].mean(axis=(0, 1))
    assert centre[0] > 250 and centre[2] > 150 > centre[1] - 40  # -Z shows +X's (1, .5, .5)
    dim = image_probe(http, info["id"], n, intensity=0.25)
    assert np.abs(dim - srgb8(0.25 * direction_sky(n, "fov"))).max() <= 1


def test_ggx_of_an_image_on_an_empty_scene(http: AsgiClient) -> None:
    """cmgen as an API: the prefiltered chain of an uploaded image. A constant image stays
    constant at every roughness (the lobe integrates to 1)."""
    from tests.readers import levels_from_ktx2

    grey = np.full((32, 64, 3), 0.25, dtype=np.float32)
    info = upload(http, exr_file(grey), "exr")
    bg = {"type": "image", "image": info["id"]}
    data = render(http, 16, bg, format="ktx2", filter="ggx", pixel="rgba16f")
    levels = levels_from_ktx2(data)
    assert len(levels) == 5
    for level in levels:
        assert np.allclose(level[..., :3].astype(np.float64), 0.25, atol=2e-3)


def test_an_image_background_lights_the_scene(http: AsgiClient) -> None:
    """Sky light comes from whatever the sky pass draws, an image too: a white Lambertian
    sphere under a constant image of radiance 0.25 reads 0.25 (the furnace test, to the
    volume's precision), and nothing with sky_light 0."""
    from tests.readers import levels_from_ktx2

    info = upload(http, exr_file(np.full((32, 64, 3), 0.25, dtype=np.float32)), "exr")
    sphere = {
        "type": "sphere",
        "center": [0, 0, -3],
        "radius": 1.0,
        "material": {"color": [1, 1, 1], "roughness": 1.0, "metallic": 0.0},
    }
    seen = []
    for sky_light in (1.0, 0.0):
        body = {
            "size": 16,
            "format": "ktx2",
            "pixel": "rgba16f",
            "scene": {
                "background": {"type": "image", "image": info["id"]},
                "ambient": [0, 0, 0],
                "sky_light": sky_light,
                "bounces": 0,
                "objects": [sphere],
            },
        }
        r = http.post("/cubemap", json=body)
        assert r.status_code == 200, r.text
        nz = levels_from_ktx2(r.content)[0][5].astype(np.float64)  # -Z face, the sphere
        seen.append(nz[6:10, 6:10, :3])
    # within 3%: the irradiance volume resolves occlusion at its grid's spacing, and a lone
    # sphere a cell wide reads a little dark (docs/lighting.md, "Limits"; 2.4% here)
    assert np.allclose(seen[0], 0.25, rtol=0.03), seen[0]
    assert np.abs(seen[1]).max() < 1e-3


# --- what is stored -----------------------------------------------------------------------


def test_upload_is_content_addressed_and_served_back(http: AsgiClient) -> None:
    data = exr_file(direction_equirect(8))
    first = http.post("/images", content=data, headers={"Content-Type": TYPES["exr"]})
    again = http.post("/images", content=data, headers={"Content-Type": TYPES["exr"]})
    assert (first.status_code, again.status_code) == (201, 200), first.text
    image_id = first.json()["id"]
    assert image_id == hashlib.sha256(data).hexdigest()
    assert first.headers["location"] == f"/images/{image_id}"
    assert http.get(f"/images/{image_id}").json() == first.json()
    file = http.get(f"/images/{image_id}/file")
    assert file.status_code == 200 and file.content == data
    assert file.headers["content-type"] == "image/x-exr"
    assert file.headers["etag"] == f'"{image_id}"'
    part = http.get(f"/images/{image_id}/file", headers={"Range": "bytes=0-3"})
    assert (part.status_code, part.content) == (206, b"v/1\x01")
    assert (
        http.get(
            f"/images/{image_id}/file", headers={"If-None-Match": file.headers["etag"]}
        ).status_code
        == 304
    )
    problem(http.get(f"/images/{'e' * 64}"), 404)


# --- hostile and wrong uploads: 4xx naming the field, never 5xx -----------------------------


def test_wrong_content_type_is_415_and_wrong_magic_is_422(http: AsgiClient) -> None:
    data = hdr_file(direction_equirect(8))
    problem(http.post("/images", content=data, headers={"Content-Type": "text/plain"}), 415)
    problem(http.post("/images", content=data), 415)
    body = problem(
        http.post("/images", content=data, headers={"Content-Type": "image/png"}), 422, "body"
    )
    assert "Radiance" in body["errors"][0]["message"]
    problem(http.post("/images", content=b"", headers={"Content-Type": TYPES["exr"]}), 422, "body")


@pytest.mark.parametrize("fmt", ["hdr", "exr", "png"])
def test_truncated_and_corrupt_files_are_422(http: AsgiClient, fmt: str) -> None:
    eq = direction_equirect(16)
    data = {"hdr": hdr_file, "exr": exr_file, "png": png16_file}[fmt](eq)
    for cut in (len(data) // 2, len(data) * 9 // 10, 40, 12):
        r = http.post("/images", content=data[:cut], headers={"Content-Type": TYPES[fmt]})
        problem(r, 422, "body")
    rng = np.random.default_rng(7)
    for _ in range(6):  # flipped bytes after the magic: refused or read, never a 5xx
        bad = bytearray(data)
        for i in rng.integers(8, len(bad), 8):
            bad[i] ^= 0xFF
        r = http.post("/images", content=bytes(bad), headers={"Content-Type": TYPES[fmt]})
        assert r.status_code in (200, 201, 422), r.text


def test_huge_declared_dimensions_are_refused_from_the_header(http: AsgiClient) -> None:
    """Headers that claim 20 G pixels with a few bytes of data: refused before any decode
    (a decode would try to allocate 240 GB)."""
    ihdr = struct.pack(">IIBBBBB", 200_000, 100_000, 16, 2, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", zlib.compress(b"\0"))
    hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n" + b"\x02\x02" * 64
    exr = bytearray(exr_file(direction_equirect(8)))
    at = exr.index(b"dataWindow\x00box2i\x00") + len(b"dataWindow\x00box2i\x00") + 4
    exr[at : at + 16] = struct.pack("<4i", 0, 0, 199_999, 99_999)
    for fmt, data in (("png", png), ("hdr", hdr), ("exr", bytes(exr))):
        r = http.post("/images", content=data, headers={"Content-Type": TYPES[fmt]})
        body = problem(r, 422, "body")
        assert "20000000000 pixels" in body["errors"][0]["message"], body
    # One pixel row over the configured pixel limit (CUBEPROBE_MAX_IMAGE_PIXELS)
    big = hdr_file(np.zeros((257, 514, 3), np.float32))
    body = problem(http.post("/images", content=big, headers={"Content-Type": TYPES["hdr"]}), 422)
    assert "CUBEPROBE_MAX_IMAGE_PIXELS" in body["errors"][0]["message"]


def test_no_layout_and_too_many_bytes(http: AsgiClient) -> None:
    odd = exr_file(np.zeros((10, 30, 3), np.float32))
    body = problem(http.post("/images", content=odd, headers={"Content-Type": TYPES["exr"]}), 422)
    assert "matches no layout" in body["errors"][0]["message"]
    huge = b"#?RADIANCE\n" + b"#" * MAX_IMAGE_BYTES
    problem(http.post("/images", content=huge, headers={"Content-Type": TYPES["hdr"]}), 413)


def test_requests_naming_an_unknown_or_unusable_image_are_422(http: AsgiClient) -> None:
    bg = {"type": "image", "image": "f" * 64}
    r = http.post("/cubemap", json={"size": 8, "scene": {"background": bg}})
    problem(r, 422, "scene.background.image")
    r = http.post("/cubemap", json={"size": 8, "scene": {"background": {**bg, "image": "nope"}}})
    problem(r, 422, "scene.background.image")
    info = upload(http, exr_file(direction_equirect(8)), "exr")
    seam = {"type": "image", "image": info["id"], "seam": "none"}
    r = http.post("/cubemap", json={"size": 8, "scene": {"background": seam}})
    problem(r, 422, "scene.background.seam")


def test_batches_check_the_image_and_render_it(http: AsgiClient) -> None:
    unknown = {"type": "image", "image": "ab" * 32}
    body = {"scene": {"background": unknown}, "probes": [{"position": [0, 0, 0]}]}
    problem(http.post("/batches", json=body), 422, "scene.background.image")
    info = upload(http, exr_file(direction_equirect(32)), "exr")
    bg = {"type": "image", "image": info["id"]}
    body = {
        "scene": {"background": bg},
        "defaults": {"size": 8},
        "probes": [{"position": [1, 2, 3]}],
    }
    r = http.post("/batches", json=body)
    assert r.status_code in (201, 202), r.text
    state = wait_until(
        lambda: (
            (now := http.get(f"/batches/{r.json()['id']}").json())["status"] in ("done", "failed")
            and now
        ),
        what="the batch ended",
    )
    assert state["status"] == "done" and state["done"] == 1, state


def test_linear_hdr_cross_round_trip_keeps_values_above_one(http: AsgiClient) -> None:
    """Our KTX2 RGBA16F faces (radiance up to ~4 with exposure 4) laid out here as an EXR
    horizontal cross (README placement, tests/readers.CROSS_H) come back texel for texel."""
    from tests.readers import CROSS_H, levels_from_ktx2

    n = 8
    sky = {"type": "gradient", "zenith": [0.2, 0.5, 1.0], "horizon": [1, 0.9, 0.7]}
    ktx = render(http, n, sky, format="ktx2", pixel="rgba16f", exposure=4.0)
    faces = levels_from_ktx2(ktx)[0][..., :3].astype(np.float32)
    assert faces.max() > 3.0
    cross = np.zeros((3 * n, 4 * n, 3), np.float32)
    for face, (r, c) in CROSS_H.items():
        cross[r * n : (r + 1) * n, c * n : (c + 1) * n] = faces[face]
    info = upload(http, exr_file(cross), "exr")
    assert (info["layout"], info["face_size"]) == ("cross-horizontal", n)
    bg = {"type": "image", "image": info["id"]}
    back = levels_from_ktx2(render(http, n, bg, format="ktx2", pixel="rgba16f"))[0]
    assert np.allclose(back[..., :3].astype(np.float32), faces, rtol=2e-3, atol=1e-4)


# --- issue 23: what child processes print stays JSON -------------------------------------------


def _png_with_a_bad_crc(h: int) -> bytes:
    """A valid 2h x h sRGB PNG plus a tEXt chunk whose CRC is wrong: libpng accepts the file
    and prints `libpng warning: tEXt: CRC error` to file descriptor 2 itself."""
    ok, buf = cv2.imencode(".png", np.full((h, 2 * h, 3), 128, np.uint8))
    assert ok
    data = buf.tobytes()
    bad = png_chunk(b"tEXt", b"k\0v")[:-4] + b"\0\0\0\1"
    return data[:33] + bad + data[33:]  # after the signature and IHDR


def test_every_line_the_service_prints_is_json_under_hostile_images(server: Any) -> None:
    import json

    import httpx

    start = len(server.log())
    truncated_exr = exr_file(np.ones((8, 16, 3), np.float32))[:-10]  # OpenEXR prints too
    with httpx.Client(base_url=server.url, timeout=120) as http:
        png = http.post(
            "/images", content=_png_with_a_bad_crc(8), headers={"Content-Type": TYPES["png"]}
        )
        assert png.status_code in (200, 201), png.text
        exr = http.post("/images", content=truncated_exr, headers={"Content-Type": TYPES["exr"]})
        assert exr.status_code == 422, exr.text
        background = {"type": "image", "image": png.json()["id"]}
        probe = http.post("/cubemap", json={"size": 8, "scene": {"background": background}})
        assert probe.status_code == 200, probe.text  # the render worker decodes it too
    # The log is written by other processes: wait for the workers' lines, bounded.
    wait_until(
        lambda: server.log()[start:].count("libpng warning") >= 2,
        30,
        "the workers' libpng warnings in the log",
    )
    lines = server.log()[start:].splitlines()
    stray = []
    records = []
    for line in lines:
        try:
            records.append(json.loads(line))
        except ValueError:
            stray.append(line)
    assert not stray, "plain text in the server log:\n" + "\n".join(stray[:20])
    child = [r for r in records if r.get("logger") == "cubeprobe.child"]
    roles = {r["role"] for r in child if "libpng warning" in r["msg"]}
    assert roles == {"validator", "render-worker"}, child
    assert any("EXR" in r["msg"] or "exr" in r["msg"] for r in child), child
