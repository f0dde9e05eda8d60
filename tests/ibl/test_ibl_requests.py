"""The request side of filters and SH: validation naming the field, cache keys, the service
(GET by .json), batches with probes.json, and ktx-parse reading the cubeprobe.filter key."""

from __future__ import annotations

import io
import json
import time
import zipfile
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from app.batches.keys import SceneKeys
from app.batches.local import run_local
from app.respond import download_name
from renderer.cache_key import cache_key, canonical_json
from renderer.request import RenderRequest
from renderer.validate import field_path, validate_request
from tests.service.conftest import LiveServer, server, unique_request  # noqa: F401
from tests.waiting import wait_until

from .common import DIRECTION_SKY, ktx2_levels, render


def _fields(body: dict[str, Any]) -> list[str]:
    with pytest.raises(ValidationError) as info:
        validate_request(body)
    return [field_path(tuple(e["loc"])) for e in info.value.errors()]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"filter": "ggx"}, "filter"),  # png: no mip chain
        ({"filter": "blur"}, "filter"),
        ({"format": "sh", "size": 512}, "size"),
        ({"format": "sh", "filter": "lambertian"}, "filter"),
        ({"format": "sh", "layout": "equirect"}, "layout"),
        ({"format": "sh", "mipmaps": True}, "mipmaps"),
        ({"format": "sh", "pixel": "rgba16f"}, "pixel"),
    ],
)
def test_bad_combinations_name_the_field(body: dict[str, Any], field: str) -> None:
    assert field in _fields(body)


def test_good_combinations() -> None:
    validate_request({"filter": "lambertian", "layout": "equirect"})
    validate_request({"filter": "lambertian", "format": "ktx2", "mipmaps": True})
    validate_request({"filter": "ggx", "format": "ktx2", "pixel": "rgba16f", "seam": "none"})
    validate_request({"format": "sh", "size": 256, "samples": 4})


def test_default_filter_keeps_every_existing_key() -> None:
    plain = validate_request({"size": 64})
    assert "filter" not in canonical_json(plain)
    assert cache_key(plain) == cache_key(validate_request({"size": 64, "filter": "none"}))
    assert cache_key(plain) != cache_key(validate_request({"size": 64, "filter": "lambertian"}))


def test_ggx_mipmaps_true_and_false_are_one_request() -> None:
    """A ggx map is always the whole chain: `mipmaps` cannot change it, so validation gives
    it its one form (mipmaps true) and the key, the download name and a batch's key follow.
    Lambertian maps and plain probes do have a one-level form."""

    def req(**fields: Any) -> Any:
        return validate_request({"size": 16, "format": "ktx2", **fields})

    def key(**fields: Any) -> str:
        return cache_key(req(**fields))

    assert req(filter="ggx").mipmaps is True
    assert key(filter="ggx") == key(filter="ggx", mipmaps=True)
    assert key(filter="ggx", pixel="rgba16f") == key(filter="ggx", pixel="rgba16f", mipmaps=True)
    assert key(filter="ggx") != key(filter="ggx", pixel="rgba16f")
    assert key(filter="lambertian") != key(filter="lambertian", mipmaps=True)
    assert key() != key(mipmaps=True)
    # The canonical text reads back as the same request (test_cache_keys' invariant), and a
    # ggx request with mipmaps true is keyed as it always was.
    canon = canonical_json(req(filter="ggx"))
    assert RenderRequest.model_validate_json(canon) == req(filter="ggx", mipmaps=True)
    assert '"mipmaps":true' in canon
    assert download_name(req(filter="ggx"), "k" * 64).startswith("probe-16-ggx-rgba8-mips-")
    # A batch item (keys spliced around the scene) gets the same key.
    one = req(filter="ggx", scene=DIRECTION_SKY)
    assert SceneKeys(one.scene).key(one) == key(filter="ggx", mipmaps=True, scene=DIRECTION_SKY)


def test_a_worker_renders_the_same_form() -> None:
    """A worker gets a summary (the body without its scene) and renders summary.full(): that
    is the validated request, mipmaps true, not the body parsed afresh."""
    body = {"size": 16, "format": "ktx2", "filter": "ggx", "scene": DIRECTION_SKY}
    req = validate_request(body)
    full = req.summary(json.dumps(body).encode()).full()
    assert full == req and full.mipmaps is True and cache_key(full) == cache_key(req)


def test_service_ggx_mipmaps_false_then_true_is_one_file(server: LiveServer) -> None:  # noqa: F811
    body = unique_request(size=8, format="ktx2", filter="ggx")
    with server.client() as http:
        first = http.post("/cubemap", json=body)
        assert first.status_code == 200, first.text
        assert first.headers["x-cache"] == "miss"
        second = http.post("/cubemap", json={**body, "mipmaps": True})
        assert second.status_code == 200, second.text
        assert second.headers["x-cache"] == "hit"
        assert second.headers["etag"] == first.headers["etag"]
        assert second.content == first.content
    # Rendered afresh (no cache), the two spellings give the same bytes too.
    assert render(**body) == render(**body, mipmaps=True) == first.content
    assert len(ktx2_levels(first.content)[0]) == 4


def test_ggx_ktx2_in_ktx_parse_records_the_filter() -> None:
    data = render(
        size=16, format="ktx2", filter="ggx", supercompression="zstd", scene=DIRECTION_SKY
    )
    levels, info = ktx2_levels(data)  # ktx-parse + fzstd
    assert len(levels) == 5 and levels[0].dtype.kind == "f"
    assert info["filter"] == "ggx" and info["sourceSize"] >= 16
    assert info["mapping"].startswith("roughness = level / (levelCount - 1)")
    assert [r["size"] for r in info["levels"]] == [16, 8, 4, 2, 1]


def test_service_sh_round_trip(server: LiveServer) -> None:  # noqa: F811
    body = unique_request(size=16, format="sh")
    with server.client() as http:
        first = http.post("/cubemap", json=body, headers={"Accept": "application/json"})
        assert first.status_code == 201, first.text
        url = first.json()["url"]
        assert url.endswith(".json")
        got = http.get(url)
        assert got.status_code == 200 and got.headers["content-type"] == "application/json"
        doc = got.json()
        assert len(doc["coefficients"]) == 9 and doc["basis"] == "three.js SphericalHarmonics3"
        bad = http.post("/cubemap", json={"format": "sh", "size": 4096})
        assert bad.status_code == 422 and "size" in bad.text


def test_service_batch_has_probes_json(server: LiveServer) -> None:  # noqa: F811
    body = {
        "scene": DIRECTION_SKY,
        "defaults": {"size": 8, "format": "sh", "exposure": 1.0 + time.time() % 1 / 1e3},
        "grid": {"min": [0, 0, 0], "max": [1, 2, 0], "count": [2, 3, 1]},
    }
    with server.client() as http:
        batch = http.post("/batches", json=body)
        assert batch.status_code == 202, batch.text
        batch_id = batch.json()["id"]
        wait_until(
            lambda: http.get(f"/batches/{batch_id}", params={"limit": 0}).json()["ended"],
            what="the batch ended",
        )
        zf = zipfile.ZipFile(io.BytesIO(http.get(f"/batches/{batch_id}/archive").content))
    _check_probes(zf.namelist(), json.loads(zf.read("probes.json")), zf.read)


def test_local_batch_has_probes_json(tmp_path: Path) -> None:
    body = {
        "scene": DIRECTION_SKY,
        "defaults": {"size": 8, "format": "sh"},
        "grid": {"min": [0, 0, 0], "max": [1, 2, 0], "count": [2, 3, 1]},
    }
    run_local(body, tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    doc = json.loads((tmp_path / "probes.json").read_text())
    _check_probes(names, doc, lambda name: (tmp_path / name).read_bytes())


def _check_probes(names: list[str], doc: dict[str, Any], read: Any) -> None:
    assert "probes.json" in names and "manifest.json" in names
    assert doc["basis"] == "three.js SphericalHarmonics3" and doc["count"] == 6
    cells = [p["cell"] for p in doc["probes"]]
    assert cells == [[x, y, 0] for y in range(3) for x in range(2)]  # x fastest
    assert [p["position"] for p in doc["probes"]][1] == [1.0, 0.0, 0.0]
    manifest = json.loads(read("manifest.json"))
    for entry, probe in zip(manifest["probes"], doc["probes"], strict=True):
        assert json.loads(read(entry["file"]))["coefficients"] == probe["coefficients"]
