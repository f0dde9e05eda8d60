"""`cubeprobe render` with an image background: a path to the file in the request (relative
to the request file) is read, named by its id and rendered locally; an id alone needs
--server; an unreadable image is refused without a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from renderer.cli import main
from tests.analytic import direction_sky, equirect_directions, srgb8
from tests.readers import faces_from_image, png_pixels


def _exr(path: Path, h: int = 32) -> None:
    rgb = (0.5 + 0.5 * equirect_directions(2 * h, h)).astype(np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(str(path))


def _request(tmp_path: Path, image: str) -> Path:
    req = {"size": 8, "scene": {"background": {"type": "image", "image": image}}}
    path = tmp_path / "req.json"
    path.write_text(json.dumps(req))
    return path


def test_an_image_path_renders_locally(tmp_path: Path) -> None:
    (tmp_path / "env").mkdir()
    _exr(tmp_path / "env" / "sky.exr")
    out = tmp_path / "out.png"
    assert main(["render", str(_request(tmp_path, "env/sky.exr")), "-o", str(out)]) == 0
    faces = faces_from_image(png_pixels(out.read_bytes()), "cross-horizontal")[..., :3]
    assert np.abs(faces.astype(int) - srgb8(direction_sky(8, "fov"))).max() <= 1


@pytest.mark.parametrize("image", ["a" * 64, "missing.hdr", "bad.exr"])
def test_unusable_images_are_refused_plainly(
    tmp_path: Path, image: str, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "bad.exr").write_bytes(b"v/1\x01" + b"\0" * 40)
    out = tmp_path / "out.png"
    assert main(["render", str(_request(tmp_path, image)), "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert "scene.background.image" in err or "invalid image file" in err, err
    assert "Traceback" not in err and not out.exists()


def test_server_mode_uploads_the_image_and_gives_the_same_bytes(tmp_path: Path) -> None:
    from tests.gltf.test_cli_scenes import cubeprobe
    from tests.service.conftest import run_server

    _exr(tmp_path / "sky.exr")
    request = _request(tmp_path, "sky.exr")
    assert main(["render", str(request), "-o", str(tmp_path / "local.png")]) == 0
    (tmp_path / "server").mkdir()
    with run_server(tmp_path / "server", workers=1) as live:
        for _ in range(2):  # the second upload finds the bytes stored (200)
            run = cubeprobe(
                "render", str(request), "-o", "remote.png", "--server", live.url, cwd=tmp_path
            )
            assert run.returncode == 0, run.stderr
    assert (tmp_path / "remote.png").read_bytes() == (tmp_path / "local.png").read_bytes()
