"""Issue 20, skip what changes no pixel: an all-unlit glTF scene, a black sky (colour,
gradient, image of intensity 0 or of zero texels) with nothing else to light a bounce, and
bounce probes whose sources are black build no environment chain (and an all-unlit scene
no shadow map), and their bytes are those of the same render with the chain forced (the
renderer as it was before the skip). A lit scene, a coloured sky and a black sky with a
light and bounces still build theirs."""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterator
from typing import Any

import numpy as np
import OpenEXR
import pytest

from renderer import skylight
from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import MemoryScenes

SUN = {"type": "directional", "direction": [0.3, -1.0, -0.2], "intensity": 3.0}
BLACK = {"type": "color", "color": [0, 0, 0]}


class MemoryImages:
    def __init__(self, data: bytes) -> None:
        self.id, self.data = hashlib.sha256(data).hexdigest(), data

    def read(self, image_id: str) -> bytes:
        return self.data


def exr(value: float) -> bytes:
    """A constant equirect EXR."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    fd, path = tempfile.mkstemp(suffix=".exr")
    os.close(fd)
    try:
        with OpenEXR.File(header, {"RGB": np.full((16, 32, 3), value, np.float32)}) as f:
            f.write(path)
        with open(path, "rb") as fh:
            return fh.read()
    finally:
        os.unlink(path)


def lit_objects() -> list[dict[str, Any]]:
    floor = {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [8, 8]}
    ball = {
        "type": "sphere",
        "center": [0.5, 0, -2],
        "radius": 0.7,
        "material": {"color": [0.9, 0.9, 0.9], "roughness": 0.3, "metallic": 0.5},
    }
    return [floor, ball]


def unlit_glb() -> bytes:
    b = GltfBuilder()
    mat = b.add_material(base_color=(0.8, 0.3, 0.1, 1), unlit=True)
    pos, uv, idx = quad_arrays(2.0, 2.0)
    prim = b.primitive(pos, idx, uv0=uv, material=mat)
    b.add_node(mesh=b.add_mesh([prim]), translation=(0.0, 0.0, -2.0), root=True)
    return b.glb()


def render(body: dict[str, Any], **sources: Any) -> bytes:
    req = {"size": 16, "format": "ktx2", "pixel": "rgba16f", "mipmaps": False, **body}
    return render_request(validate_request(req), **sources).data


@pytest.fixture
def history() -> Iterator[tuple[Any, Any]]:
    r = get_renderer()
    r.environments.clear()
    r.shadow_maps.clear()
    r.environments.history.clear()
    r.shadow_maps.history.clear()
    yield r.environments.history, r.shadow_maps.history


def forced(monkeypatch: pytest.MonkeyPatch, body: dict[str, Any], **sources: Any) -> bytes:
    """`body` rendered as before the skip: the chain and the shadow maps always built."""
    get_renderer().environments.clear()
    with monkeypatch.context() as m:
        m.setattr(skylight, "chain_changes_pixels", lambda *a: True)
        m.setattr(skylight, "reads_light", lambda *a: True)
        return render(body, **sources)


def test_all_unlit_scene_builds_no_chain_and_no_shadow_map(
    history: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    scenes = MemoryScenes()
    sky = {"type": "gradient"}
    body = {"scene": {"gltf": scenes.add(unlit_glb()), "background": sky, "lights": [SUN]}}
    data = render(body, scenes=scenes)
    assert not history[0] and not history[1]
    assert data == forced(monkeypatch, body, scenes=scenes)
    assert history[0] and history[1]  # the forced render did build both


BLACK_SKIES = [
    BLACK,
    {"type": "gradient", "zenith": [0, 0, 0], "horizon": [0, 0, 0], "ground": [0, 0, 0]},
]


@pytest.mark.parametrize("sky", BLACK_SKIES)
def test_black_sky_at_bounce_0_builds_no_chain(
    sky: dict[str, Any], history: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    body = {"scene": {"background": sky, "lights": [SUN], "objects": lit_objects(), "bounces": 0}}
    data = render(body)
    assert not history[0]
    assert data == forced(monkeypatch, body)


@pytest.mark.parametrize("zero", ["intensity", "texels"])
def test_black_image_sky_with_nothing_lit_builds_no_chain(
    zero: str, history: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    images = MemoryImages(exr(1.0 if zero == "intensity" else 0.0))
    bg = {"type": "image", "image": images.id, "intensity": 0.0 if zero == "intensity" else 1.0}
    body = {"scene": {"background": bg, "ambient": [0, 0, 0], "objects": lit_objects()}}
    body["scene"]["bounces"] = 2
    data = render(body, images=images)
    assert not history[0]
    assert data == forced(monkeypatch, body, images=images)


def test_bounces_without_sources_build_no_chain(
    history: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Black sky, no light, no ambient, no emission: every bounce probe is black."""
    scene = {"background": BLACK, "ambient": [0, 0, 0], "objects": lit_objects(), "bounces": 3}
    body = {"scene": scene}
    data = render(body)
    assert not history[0]
    assert data == forced(monkeypatch, body)


@pytest.mark.parametrize(
    "source",
    [
        {"lights": [SUN]},
        {"ambient": [0.2, 0.2, 0.2]},
        {"emissive": [0.0, 0.0, 2.0]},
    ],
    ids=["light", "ambient", "emissive"],
)
def test_black_sky_with_a_source_still_bounces(
    source: dict[str, Any], history: tuple[Any, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The bounce probe is lit by the source: its environment is built (and changes the
    probe), after the black sky's mask, rendered for its distances (the irradiance
    volume's); the bounce probe finds that mask cached."""
    objects = lit_objects()
    if "emissive" in source:
        objects[0]["material"] = {"color": [0, 0, 0], "emissive": source["emissive"]}
    scene = {"background": BLACK, "ambient": [0, 0, 0], "objects": objects, "bounces": 1}
    scene.update({k: v for k, v in source.items() if k != "emissive"})
    body = {"scene": scene}
    data = render(body)
    keys = [key for key, h in history[0] if h == "miss"]
    assert len(keys) == 2 and keys[0].startswith(skylight.chain.SKY_MASK)
    assert not keys[1].startswith(skylight.chain.SKY_MASK)
    assert data == forced(monkeypatch, body)
    assert data != render({"scene": {**scene, "bounces": 0}})  # the bounce changed pixels


@pytest.mark.parametrize("sky", [{"type": "color", "color": [0, 0, 1]}, {"type": "gradient"}])
def test_lit_scene_under_a_sky_builds_its_chain(sky: dict[str, Any], history: Any) -> None:
    body = {"scene": {"background": sky, "objects": lit_objects(), "bounces": 0}}
    data = render(body)
    assert [h for _, h in history[0]] == ["miss"]
    assert data != render({"scene": {**body["scene"], "sky_light": 0.0}})
