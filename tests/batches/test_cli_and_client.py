"""`cubeprobe batch` against a live server gives the same OUTDIR as `--local`, byte for byte;
Ctrl-C leaves a job that `--resume ID` finishes; the Python client follows and downloads."""

from __future__ import annotations

import json
import signal
import subprocess
import zipfile
from pathlib import Path
from typing import Any

from app.batches.progress import BatchProgress
from app.client import CubeprobeClient, CubeprobeError
from tests.service.conftest import CUBEPROBE, LiveServer

from .conftest import grid_batch, scene, unique_defaults

TIMEOUT_S = 120


def _cli(*args: str, **kwargs: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [CUBEPROBE, "batch", *args], capture_output=True, text=True, timeout=TIMEOUT_S, **kwargs
    )


def _tree(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir())}


def test_cli_server_and_local_give_the_same_outdir(
    batch_server: LiveServer, tmp_path: Path
) -> None:
    body = {
        "scene": scene(),
        "defaults": unique_defaults(size=24),
        "probes": [
            {"position": [0.0, 1.0, 0.0], "name": "centre"},
            {"position": [1.5, 1.0, 0.5]},
            {"position": [-1.0, 0.5, 1.0], "name": "ktx", "format": "ktx2", "mipmaps": True},
            {"position": [0.0, 2.0, -1.0], "layout": "faces", "seam": "none"},
            {"position": [0.5, 1.0, 0.5], "layout": "equirect", "samples": 4},
            {
                "position": [0.0, 1.0, 1.0],
                "name": "dds",
                "format": "dds",
                "mipmaps": True,
                "pixel": "rgba16f",
            },
        ],
    }
    spec = tmp_path / "batch.json"
    spec.write_text(json.dumps(body))
    served = _cli(str(spec), "--server", batch_server.url, "-o", str(tmp_path / "served"))
    assert served.returncode == 0, served.stderr
    local = _cli(str(spec), "--local", "-o", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    served_tree, local_tree = _tree(tmp_path / "served"), _tree(tmp_path / "local")
    assert list(served_tree) == [
        "00000-centre.png", "00001.png", "00002-ktx.ktx2", "00003.zip", "00004.png",
        "00005-dds.dds", "manifest.json",
    ]  # fmt: skip
    assert served_tree == local_tree
    doc = json.loads(served_tree["manifest.json"])
    assert [p["file"] for p in doc["probes"]] == list(served_tree)[:-1]
    ktx = doc["probes"][2]
    assert ktx["levels"] == [24, 12, 6, 3, 1] and ktx["level_lookup_scales"][1] == 11 / 12
    assert doc["probes"][3]["seam"] == "none" and doc["probes"][3]["lookup_scale"] == 1.0
    dds = doc["probes"][5]
    assert (dds["format"], dds["media_type"], dds["extension"], dds["layout"]) == (
        "dds", "image/vnd-ms.dds", "dds", None,
    )  # fmt: skip
    assert dds["levels"] == [24, 12, 6, 3, 1] and dds["pixel"] == "rgba16f"
    assert served_tree["00005-dds.dds"][:4] == b"DDS "


def test_cli_reports_an_invalid_batch(batch_server: LiveServer, tmp_path: Path) -> None:
    spec = tmp_path / "bad.json"
    probes = [{"position": [0, 0, 0]}] * 7 + [{"position": [0, 0, 0], "size": -1}]
    spec.write_text(json.dumps({"scene": scene(), "probes": probes}))
    for where in (["--server", batch_server.url], ["--local"]):
        run = _cli(str(spec), *where, "-o", str(tmp_path / "out"))
        assert run.returncode == 2, run.stderr
        assert "probes[7].size" in run.stderr


def test_ctrl_c_leaves_a_resumable_job(slow_server: LiveServer, tmp_path: Path) -> None:
    spec = tmp_path / "batch.json"
    spec.write_text(json.dumps(grid_batch((3, 3, 2))))  # 18 items, about 1 s
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [CUBEPROBE, "batch", str(spec), "--server", slow_server.url, "-o", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        # A suite started in the background (`make test &`) ignores SIGINT, and so would the
        # CLI it starts (Python keeps an ignored SIGINT ignored): give it the default back.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()  # "batch ID: 18 probes", printed once submitted
        batch_id = line.split()[1].rstrip(":")
        # From that line on the CLI follows the batch (18 renders of 0.1 s each at least on
        # two workers, so it is still running): Ctrl-C now, not after a guess at the clock.
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, line + rest
    assert f"--resume {batch_id}" in rest
    with slow_server.client() as http:
        assert http.get(f"/batches/{batch_id}").json()["status"] != "cancelled"
    resumed = _cli("--resume", batch_id, "--server", slow_server.url, "-o", str(out))
    assert resumed.returncode == 0, resumed.stderr
    files = sorted(p.name for p in out.iterdir())
    assert len(files) == 19 and files[-1] == "manifest.json"


def test_python_client(batch_server: LiveServer, tmp_path: Path) -> None:
    seen: list[BatchProgress] = []
    with CubeprobeClient(batch_server.url) as client:
        body = grid_batch((2, 1, 2))
        created = client.submit_batch(body)
        final = client.wait(created["id"], on_progress=seen.append, timeout=TIMEOUT_S)
        assert final["status"] == "done" and final["done"] == 4
        assert seen[-1].event == "end" and seen[-1].finished == 4
        assert [p.done for p in seen] == sorted(p.done for p in seen)
        items = list(client.batch_items(created["id"], page=3))
        assert [i["index"] for i in items] == [0, 1, 2, 3]
        path = client.download(created["id"], tmp_path / "batch.zip")
        with zipfile.ZipFile(path) as zf:
            assert len(zf.namelist()) == 5
            first = zf.read(json.loads(zf.read("manifest.json"))["probes"][0]["file"])
        assert first == client.fetch(items[0]["url"])
        single = {**body["defaults"], "scene": body["scene"], "position": items[0]["position"]}
        assert client.render(single) == first
        cancelled = client.cancel_batch(created["id"])
        assert cancelled["status"] == "done"  # an ended batch stays as it is
        try:
            client.submit_batch({"scene": scene(), "probes": []})
        except CubeprobeError as exc:
            assert exc.status == 422 and exc.problem is not None
            assert exc.problem["errors"][0]["field"] == "probes"
        else:
            raise AssertionError("an empty batch was accepted")
