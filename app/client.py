"""A small typed client for the service (used by `cubeprobe render --server URL`)."""

from __future__ import annotations

import email.utils
import json
import os
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import httpx

from renderer.request import RenderRequest

from .batches.progress import BatchProgress, progress_events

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

    # -- scenes (POST /scenes and friends) -------------------------------------------------
    def has_scene(self, scene_id: str) -> bool:
        """Whether the server stores this scene (HEAD /scenes/{id})."""
        response = self._http.head(f"/scenes/{scene_id}")
        if response.status_code == 404:
            return False
        if response.is_error:
            self._raise(response)
        return True

    def upload_scene(
        self, data: bytes, media_type: str | None = None, skip_if_stored: bool = True
    ) -> dict[str, Any]:
        """Upload a GLB or self-contained glTF (media type from its first bytes when not
        given); returns the summary ({id, url, triangles, ...}). With `skip_if_stored`,
        `HEAD /scenes/{id}` first and no upload when the server already has the bytes."""
        import hashlib

        scene_id = hashlib.sha256(data).hexdigest()
        if skip_if_stored and self.has_scene(scene_id):
            return dict(self._send("GET", f"/scenes/{scene_id}").json())
        media = media_type or ("model/gltf-binary" if data[:4] == b"glTF" else "model/gltf+json")
        headers = {"Content-Type": media}
        return dict(self._send("POST", "/scenes", content=data, headers=headers).json())

    def upload_image(self, data: bytes, media_type: str) -> dict[str, Any]:
        """Upload an HDR environment image (POST /images); returns its summary. The same
        bytes again answer 200 with the stored summary, so no HEAD is needed first."""
        headers = {"Content-Type": media_type}
        return dict(self._send("POST", "/images", content=data, headers=headers).json())

    def scene(self, scene_id: str) -> dict[str, Any]:
        """A stored scene's summary."""
        return dict(self._send("GET", f"/scenes/{scene_id}").json())

    def delete_scene(self, scene_id: str) -> None:
        self._send("DELETE", f"/scenes/{scene_id}")

    # -- batches (POST /batches and friends) ---------------------------------------------
    def submit_batch(self, batch: Mapping[str, Any] | str | bytes) -> dict[str, Any]:
        """Submit a batch body ({scene, defaults, probes | grid}); returns {id, total,
        status_url, events_url, archive_url}. An invalid batch raises CubeprobeError 422."""
        body = batch.encode() if isinstance(batch, str) else batch
        if not isinstance(body, bytes):
            body = json.dumps(dict(body)).encode()
        headers = {"Content-Type": "application/json"}
        return dict(self._send("POST", "/batches", content=body, headers=headers).json())

    def batch(self, batch_id: str, offset: int = 0, limit: int | None = None) -> dict[str, Any]:
        """The batch's state and one page of its items."""
        params: dict[str, int] = {"offset": offset}
        if limit is not None:
            params["limit"] = limit
        return dict(self._send("GET", f"/batches/{batch_id}", params=params).json())

    def batch_items(self, batch_id: str, page: int = 1000) -> Iterator[dict[str, Any]]:
        """Every item of a batch, page by page."""
        offset = 0
        while True:
            state = self.batch(batch_id, offset, page)
            yield from state["items"]
            if not state["next"] or not state["items"]:
                return
            offset = state["items"][-1]["index"] + 1

    def cancel_batch(self, batch_id: str) -> dict[str, Any]:
        """Cancel what has not started; returns the batch's counts."""
        return dict(self._send("DELETE", f"/batches/{batch_id}").json())

    def events(self, batch_id: str, read_timeout: float = 120.0) -> Iterator[BatchProgress]:
        """The batch's SSE stream, one BatchProgress per event, until `end` or the
        connection closes (the server heartbeats well within `read_timeout`)."""
        timeout = httpx.Timeout(self._http.timeout.connect, read=read_timeout)
        for attempt in range(self.retries + 1):
            with self._http.stream(
                "GET", f"/batches/{batch_id}/events", timeout=timeout
            ) as response:
                if response.status_code == 503 and attempt < self.retries:
                    wait = retry_after_seconds(response.headers.get("retry-after"))
                    time.sleep(min(wait, self.max_wait_s))
                    continue
                if response.is_error:
                    response.read()
                    self._raise(response)
                yield from progress_events(response.iter_lines())
                return

    def wait(
        self,
        batch_id: str,
        on_progress: Callable[[BatchProgress], None] | None = None,
        timeout: float | None = None,
        reconnect_s: float = 1.0,
    ) -> dict[str, Any]:
        """Follow the batch until it ends (reconnecting if the server restarts); returns
        its final state. TimeoutError after `timeout` seconds."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                for progress in self.events(batch_id):
                    if on_progress is not None:
                        on_progress(progress)
                    if progress.event == "end":
                        return self.batch(batch_id, limit=0)
                state = self.batch(batch_id, limit=0)
                if state["ended"]:
                    return state
            except httpx.TransportError:
                pass  # the server went away; it resumes the batch when it is back
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"batch {batch_id} did not end within {timeout} s")
            time.sleep(reconnect_s)

    def download(self, batch_id: str, path: str | Path) -> Path:
        """Stream the batch's archive (finished items + manifest.json) to `path`."""
        path = Path(path)
        part = path.with_name(path.name + ".part")
        with self._http.stream("GET", f"/batches/{batch_id}/archive") as response:
            if response.is_error:
                response.read()
                self._raise(response)
            with open(part, "wb") as out:
                for chunk in response.iter_bytes():
                    out.write(chunk)
        part.replace(path)
        return path

    def _raise(self, response: httpx.Response) -> None:
        try:
            problem = response.json()
        except ValueError:
            problem = None
        raise CubeprobeError(response.status_code, problem, response.text)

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
