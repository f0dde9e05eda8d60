"""`cubeprobe render` and `cubeprobe batch` with glTF files: a .glb/.gltf as SCENE, a request
file naming its file by a relative path, and --server (upload once, skipped when stored):
the CLI with a path and the server with the id give the same bytes."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from tests.gltf.samples import SAMPLES
from tests.service.conftest import CUBEPROBE, LiveServer, run_server

SHARED = SAMPLES.resolve()
# A .gltf whose .bin and .png lie beside it: the CLI must read and pack them.
ASSET = SHARED / "TextureCoordinateTest" / "TextureCoordinateTest.gltf"
FLAGS = ["--size", "16", "--position", "0", "0", "2.5"]


def cubeprobe(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_API")}
    return subprocess.run(
        [CUBEPROBE, *args], cwd=cwd, capture_output=True, text=True, timeout=180, env=env
    )


def _request_file(tmp: Path) -> Path:
    """A request in its own folder naming the asset by a path relative to that folder."""
    folder = tmp / "requests"
    folder.mkdir(exist_ok=True)
    path = folder / "probe.json"
    relative = os.path.relpath(ASSET, folder)
    path.write_text(
        json.dumps(
            {
                "size": 16,
                "position": [0, 0, 2.5],
                "scene": {"gltf": relative, "ambient": [0.1, 0.1, 0.1]},
            }
        )
    )
    return path


def _posts(live: LiveServer, status: str) -> float:
    return live.metric(
        "cubeprobe_http_requests_total", route="/scenes", method="POST", status=status
    )


@pytest.mark.slow
def test_cli_paths_and_the_server_with_the_id_give_the_same_bytes(tmp_path: Path) -> None:
    # A .gltf as SCENE, rendered here.
    local = cubeprobe("render", str(ASSET), "-o", "local.png", *FLAGS, cwd=tmp_path)
    assert local.returncode == 0, local.stderr
    png = (tmp_path / "local.png").read_bytes()
    assert png.startswith(b"\x89PNG")
    request = _request_file(tmp_path)
    by_path = cubeprobe("render", str(request), "-o", "by-path.png", cwd=tmp_path)
    assert by_path.returncode == 0, by_path.stderr
    (tmp_path / "server").mkdir()
    with run_server(tmp_path / "server", workers=1) as live:
        first = cubeprobe(
            "render", str(request), "-o", "remote.png", "--server", live.url, cwd=tmp_path
        )
        assert first.returncode == 0, first.stderr
        assert (tmp_path / "remote.png").read_bytes() == (tmp_path / "by-path.png").read_bytes()
        assert _posts(live, "201") == 1  # uploaded once
        again = cubeprobe(
            "render",
            str(ASSET),
            "-o",
            "remote-scene.png",
            *FLAGS,
            "--server",
            live.url,
            cwd=tmp_path,
        )
        assert again.returncode == 0, again.stderr
        assert (tmp_path / "remote-scene.png").read_bytes() == png  # same bytes as local
        assert _posts(live, "201") == 1 and _posts(live, "200") == 0  # HEAD said: stored
        # A batch naming the file by path: --local and --server unpack the same files.
        batch = tmp_path / "requests" / "batch.json"
        relative = os.path.relpath(ASSET, batch.parent)
        batch.write_text(
            json.dumps(
                {
                    "scene": {"gltf": relative},
                    "defaults": {"size": 8},
                    "probes": [{"position": [0, 0, 2.5], "name": "a"}, {"position": [0.5, 0, 2]}],
                }
            )
        )
        here = cubeprobe("batch", str(batch), "--local", "--quiet", "-o", "here", cwd=tmp_path)
        assert here.returncode == 0, here.stderr
        there = cubeprobe(
            "batch", str(batch), "--server", live.url, "--quiet", "-o", "there", cwd=tmp_path
        )
        assert there.returncode == 0, there.stderr
        names = sorted(p.name for p in (tmp_path / "here").iterdir())
        assert names == sorted(p.name for p in (tmp_path / "there").iterdir())
        assert len(names) == 3  # two probes and manifest.json
        for name in names:
            assert (tmp_path / "here" / name).read_bytes() == (
                tmp_path / "there" / name
            ).read_bytes()
        assert _posts(live, "201") == 1  # the batch's scene was stored already
        # A file the server refuses: its 422 names the culprit, and the CLI exits 2.
        refused = cubeprobe(
            "render", _refused_file(tmp_path), "-o", "no.png", "--server", live.url, cwd=tmp_path
        )
        assert refused.returncode == 2, refused.stderr
        assert "EXT_future_thing" in refused.stderr and not (tmp_path / "no.png").exists()


def _refused_file(folder: Path) -> str:
    """A .gltf the importer refuses: it requires an extension nobody supports."""
    ext = ["EXT_future_thing"]
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": ext, "extensionsRequired": ext}
    (folder / "refused.gltf").write_text(json.dumps(doc))
    return str(folder / "refused.gltf")


def test_a_gltf_missing_a_file_beside_it_is_an_invalid_scene(tmp_path: Path) -> None:
    doc = json.loads(ASSET.read_text())
    (tmp_path / "broken.gltf").write_text(json.dumps(doc))  # without its .bin beside it
    run = cubeprobe("render", "broken.gltf", "-o", "x.png", cwd=tmp_path)
    assert run.returncode == 2
    assert "invalid scene file: buffers[0].uri: cannot read" in run.stderr
    assert not (tmp_path / "x.png").exists()


def test_an_id_without_a_server_or_a_refused_file_exits_2(tmp_path: Path) -> None:
    (tmp_path / "by-id.json").write_text(json.dumps({"scene": {"gltf": "ef" * 32}}))
    run = cubeprobe("render", "by-id.json", "-o", "x.png", cwd=tmp_path)
    assert run.returncode == 2 and "scene.gltf" in run.stderr
    refused = cubeprobe(
        "render", _refused_file(tmp_path), "-o", "x.png", "--size", "4", cwd=tmp_path
    )
    assert refused.returncode == 2 and "EXT_future_thing" in refused.stderr
