"""What it must show, 7: API keys (httpx ASGI transport, real worker pool)."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path

import pytest
from pydantic import ValidationError

from app.http.auth import ApiKeys
from app.settings import ServiceSettings

from .conftest import AsgiClient, asgi_app, unique_request

KEY = "correct-horse-battery-staple"
OTHER = "second-key-for-rotation"


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    with asgi_app(tmp_path_factory.mktemp("keys"), api_keys=[KEY, OTHER]) as (_, client):
        yield client


def _bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def test_post_needs_a_valid_key(keyed: AsgiClient, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    req = unique_request()
    missing = keyed.post("/cubemap", json=req)
    assert missing.status_code == 401
    assert missing.headers["content-type"] == "application/problem+json"
    assert missing.headers["www-authenticate"].startswith("Bearer")
    wrong = keyed.post("/cubemap", json=req, headers=_bearer(KEY + "x"))
    assert wrong.status_code == 401 and "not valid" in wrong.json()["detail"]
    assert keyed.post("/cubemap", json=req, headers=_bearer(KEY[:-1])).status_code == 401
    assert keyed.post("/cubemap", json=req, headers={"Authorization": KEY}).status_code == 401
    assert (
        keyed.post("/cubemap", json=req, headers={"Authorization": f"Basic {KEY}"}).status_code
        == 401
    )

    right = keyed.post("/cubemap", json=req, headers=_bearer(KEY))
    assert right.status_code == 200 and right.headers["x-cache"] == "miss"
    # Any configured key works (rotation), and the scheme is case-insensitive.
    second = keyed.post("/cubemap", json=req, headers={"Authorization": f"bearer {OTHER}"})
    assert second.status_code == 200 and second.headers["x-cache"] == "hit"

    # Reads by key stay open by default.
    assert keyed.get(right.headers["location"]).status_code == 200
    assert keyed.get("/healthz").status_code == 200

    logged = "\n".join(r.getMessage() + str(getattr(r, "fields", "")) for r in caplog.records)
    assert "cubemap" in logged  # the access log ran
    assert KEY not in logged and OTHER not in logged


def test_auth_is_checked_before_the_body_is_read(keyed: AsgiClient) -> None:
    r = keyed.post("/cubemap", content=b"not json", headers={"Content-Type": "text/plain"})
    assert r.status_code == 401


def test_protect_reads(tmp_path: Path) -> None:
    with asgi_app(tmp_path, api_keys=[KEY], protect_reads=True) as (_, client):
        posted = client.post("/cubemap", json=unique_request(), headers=_bearer(KEY))
        assert posted.status_code == 200
        loc = posted.headers["location"]
        assert client.get(loc).status_code == 401
        assert client.get(loc, headers=_bearer(OTHER)).status_code == 401
        assert client.get(loc, headers=_bearer(KEY)).content == posted.content


def test_no_keys_means_open(tmp_path: Path) -> None:
    assert not ApiKeys([]).enabled
    ApiKeys([]).check(None)  # no exception


def test_key_settings_are_validated(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CUBEPROBE_API_KEYS", f"{KEY}, {OTHER}")
    keys = ServiceSettings().api_keys
    assert [k.get_secret_value() for k in keys] == [KEY, OTHER]
    assert KEY not in repr(ServiceSettings())  # SecretStr: never in a repr or a log
    monkeypatch.setenv("CUBEPROBE_API_KEYS", '["short"]')
    with pytest.raises(ValidationError, match="at least 8"):
        ServiceSettings()
    monkeypatch.delenv("CUBEPROBE_API_KEYS")
    with pytest.raises(ValidationError, match="protect_reads needs api_keys"):
        ServiceSettings(protect_reads=True)
