"""A small typed client for the service (used by `cubeprobe render --server URL`)."""

from __future__ import annotations

import email.utils
import json
import os
import time
from collections.abc import Mapping
from types import TracebackType
from typing import Any

import httpx

from renderer.request import RenderRequest

RequestData = Mapping[str, Any] | RenderRequest | str | bytes


class CubeprobeError(Exception):
    """The server answered with an error; `problem` is its RFC 9457 body when it sent one."""

    def __init__(self, status: int, problem: dict[str, Any] | None, text: str) -> None:
        detail = (problem or {}).get("detail") or text[:200]
        super().__init__(f"cubeprobe server answered {status}: {detail}")
        self.status = status
        self.problem = problem


def retry_after_seconds(value: str | None, default: float = 1.0) -> float:
    """Retry-After as delta-seconds or an HTTP date."""
    if not value:
        return default
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return default
    return max(0.0, when.timestamp() - time.time())


class CubeprobeClient:
    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = 300.0,
        retries: int = 5,
        max_wait_s: float = 30.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        """`api_key` defaults to $CUBEPROBE_API_KEY; 503s are retried `retries` times, each
        after the server's Retry-After (at most `max_wait_s`)."""
        api_key = api_key if api_key is not None else os.environ.get("CUBEPROBE_API_KEY")
        headers = {"Authorization": f"Bearer {api_key}"} if api_key else {}
        self._http = httpx.Client(
            base_url=base_url.rstrip("/"), timeout=timeout, headers=headers, transport=transport
        )
        self.retries = retries
        self.max_wait_s = max_wait_s

    def __enter__(self) -> CubeprobeClient:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def render(self, request: RequestData) -> bytes:
        """The rendered file for a request (dict, model or JSON text)."""
        return self._post(request, accept="*/*").content

    def render_info(self, request: RequestData) -> dict[str, Any]:
        """Render (or find) and return {key, url, bytes, ...} instead of the file."""
        return dict(self._post(request, accept="application/json").json())

    def fetch(self, url_or_key: str, extension: str = "png") -> bytes:
        """A stored result by its `url` from render_info, or by key and extension."""
        path = url_or_key if url_or_key.startswith("/") else f"/cubemap/{url_or_key}.{extension}"
        return self._send("GET", path).content

    def _post(self, request: RequestData, accept: str) -> httpx.Response:
        if isinstance(request, RenderRequest):
            body = request.model_dump_json().encode()
        elif isinstance(request, str | bytes):
            body = request.encode() if isinstance(request, str) else request
        else:
            body = json.dumps(dict(request)).encode()
        headers = {"Content-Type": "application/json", "Accept": accept}
        return self._send("POST", "/cubemap", content=body, headers=headers)

    def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        for attempt in range(self.retries + 1):
            response = self._http.request(method, path, **kwargs)
            if response.status_code == 503 and attempt < self.retries:
                wait = retry_after_seconds(response.headers.get("retry-after"))
                time.sleep(min(wait, self.max_wait_s))
                continue
            if response.is_error:
                try:
                    problem = response.json()
                except ValueError:
                    problem = None
                raise CubeprobeError(response.status_code, problem, response.text)
            return response
        raise AssertionError("unreachable")
