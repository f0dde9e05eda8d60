"""The inputs of a render that do not travel in its Celery task: uploaded glTF scenes and
images, and the body of a request over INLINE_BYTES (whose summary is the task's request).

They are staged in the shared tier's Redis, one string per input:

- `cubeprobe:input:scene:<id>`, `cubeprobe:input:image:<id>`: the uploaded file's bytes
  (content-addressed: the id is their SHA-256, which the worker checks), with a TTL of
  `input_ttl_s` that every render using them refreshes (the replica's PEXPIRE before it
  sends the task, the worker's GETEX when it reads them). Redis holds the inputs used in the
  last TTL, nothing else.
- `cubeprobe:input:body:<cache key>`: a big request body, for as long as its render is in
  flight (deleted when the replica has its answer; a TTL of the replica's wait bounds it).

The replica (InputStager) stages before it sends a task that names an input: one pipeline
of PEXPIREs (PEXPIRE answers 0 for a missing key: no script needed), and for each missing
input a read of its own store in a thread (files can be tens of MB) and a SET with the TTL,
once per input at a time however many requests ask. The worker reads with
RedisInputSource, a renderer.pipeline SceneSource/ImageSource. An input the worker does not
find (expired between the replica's PEXPIRE and its read, or Redis lost it) is reported back
as `missing`: the replica stages it again and sends the task once more.
"""

from __future__ import annotations

import asyncio
import hashlib
import logging
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from renderer.request import ImageBackground, RenderRequest

if TYPE_CHECKING:
    import redis
    import redis.asyncio

log = logging.getLogger("cubeprobe.scaleout")

PREFIX = "cubeprobe:input:"
SCENE, IMAGE, BODY = "scene", "image", "body"
# The request field a refused or unknown input is reported at (as the local pool does).
FIELDS = {SCENE: "scene.gltf", IMAGE: "scene.background.image", BODY: "body"}
UNKNOWN = {
    SCENE: "no scene with this id: upload it with POST /scenes",
    IMAGE: "no image with this id: upload it with POST /images",
    BODY: "the request body was lost before a worker read it: send the request again",
}


def input_key(kind: str, ident: str) -> str:
    return f"{PREFIX}{kind}:{ident}"


def inputs_of(req: RenderRequest) -> list[tuple[str, str]]:
    """(kind, id) of the uploaded files `req` renders from."""
    refs = []
    if req.scene.gltf is not None:
        refs.append((SCENE, req.scene.gltf.id))
    if isinstance(req.scene.background, ImageBackground):
        refs.append((IMAGE, req.scene.background.image))
    return refs


class InputUnknown(Exception):
    """The replica's own store does not have the input (deleted or evicted since the
    request was checked)."""

    def __init__(self, kind: str, ident: str) -> None:
        super().__init__(f"{FIELDS[kind]}: {UNKNOWN[kind]}")
        self.kind = kind
        self.ident = ident
        self.field = FIELDS[kind]
        self.message = UNKNOWN[kind]


class InputStager:
    """The replica's side: puts inputs into Redis before a task that needs them is sent."""

    def __init__(
        self,
        client: redis.asyncio.Redis,
        ttl_s: float,
        readers: Mapping[str, Callable[[str], bytes]],
        body_ttl_s: float,
    ) -> None:
        self.client = client
        self.ttl_ms = max(1, int(ttl_s * 1000))
        self.body_ttl_ms = max(1, int(body_ttl_s * 1000))
        self.readers = readers  # kind -> its store's read (KeyError when not stored)
        # input_hit, input_staged, input_restaged (and the executor's input_missing)
        self.counts: Counter[str] = Counter({"input_hit": 0})
        self._flights: dict[str, asyncio.Future[None]] = {}
        self._background: set[asyncio.Task[None]] = set()

    async def prepare(self, refs: list[tuple[str, str]], key: str, body: bytes | None) -> None:
        """Refresh each input's TTL and store `body` in one round trip; stage the inputs
        that were missing. InputUnknown, or redis' errors."""
        if not refs and body is None:
            return
        async with self.client.pipeline(transaction=False) as pipe:
            for kind, ident in refs:
                pipe.pexpire(input_key(kind, ident), self.ttl_ms)
            if body is not None:
                pipe.set(input_key(BODY, key), body, px=self.body_ttl_ms)
            replies = await pipe.execute()
        missing = [ref for ref, found in zip(refs, replies, strict=False) if not found]
        self.counts["input_hit"] += len(refs) - len(missing)
        for kind, ident in missing:
            await self.stage(kind, ident)

    async def restage(self, kind: str, ident: str, body: bytes | None) -> None:
        """Put an input the worker did not find back (the body from `body`)."""
        self.counts["input_restaged"] += 1
        if kind == BODY:
            if body is None:
                raise InputUnknown(kind, ident)
            await self.client.set(input_key(BODY, ident), body, px=self.body_ttl_ms)
            return
        await self.stage(kind, ident)

    async def drop_body(self, key: str) -> None:
        from redis.exceptions import RedisError

        try:
            await self.client.delete(input_key(BODY, key))
        except (RedisError, OSError):
            pass  # its TTL removes it

    async def stage(self, kind: str, ident: str) -> None:
        """Read the input from this replica's store and SET it; concurrent calls for one
        input share one read and one SET."""
        name = input_key(kind, ident)
        flight = self._flights.get(name)
        if flight is None:
            flight = asyncio.ensure_future(self._put(kind, ident))
            self._flights[name] = flight
            flight.add_done_callback(lambda done: self._forget(name, done))
        await asyncio.shield(flight)

    def _forget(self, name: str, done: asyncio.Future[None]) -> None:
        if self._flights.get(name) is done:
            del self._flights[name]
        if not done.cancelled():
            done.exception()  # retrieved: whoever awaited it has it

    async def _put(self, kind: str, ident: str) -> None:
        try:
            data = await asyncio.to_thread(self.readers[kind], ident)
        except KeyError:
            raise InputUnknown(kind, ident) from None
        await self.client.set(input_key(kind, ident), data, px=self.ttl_ms)
        self.counts["input_staged"] += 1

    def stage_soon(self, kind: str, ident: str) -> None:
        """Stage in the background (after an upload, so its first probe finds it there);
        returns at once, and a failure is only logged: the render stages it again."""
        task = asyncio.ensure_future(self._stage_logged(kind, ident))
        self._background.add(task)
        task.add_done_callback(self._background.discard)

    async def _stage_logged(self, kind: str, ident: str) -> None:
        try:
            await self.stage(kind, ident)
        except Exception as exc:
            log.warning("%s %s not staged for the remote workers: %s", kind, ident[:16], exc)

    async def stop(self) -> None:
        for task in self._background:
            task.cancel()
        await asyncio.gather(*self._background, return_exceptions=True)


@dataclass
class RedisInputSource:
    """The worker's side: a renderer.pipeline SceneSource / ImageSource reading staged inputs
    with the process's (sync) Redis client. A read refreshes the input's TTL; bytes that do
    not hash to their id are treated as missing. `missing` records what was not found, so
    the task can tell the replica (which then stages it again) instead of refusing."""

    client: redis.Redis
    kind: str
    ttl_ms: int
    missing: str | None = None

    def read(self, ident: str) -> bytes:
        data: Any = self.client.getex(input_key(self.kind, ident), px=self.ttl_ms)
        if data is None or hashlib.sha256(data).hexdigest() != ident:
            self.missing = ident
            raise KeyError(ident)
        return bytes(data)
