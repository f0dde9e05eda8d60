"""Cache keys for many requests that share one scene, without re-serialising the scene.

renderer.cache_key hashes the canonical JSON of the whole request; for a batch of 10,000
probes of a large scene that would serialise the scene 10,000 times. The canonical JSON has
sorted keys, so the scene's part is the scene's own canonical JSON: it is serialised once
and spliced in. tests/batches/test_expand.py pins the result to renderer.cache_key.cache_key.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from renderer.conventions import CONVENTIONS_VERSION
from renderer.request import RenderRequest, Scene

_PLACEHOLDER = "\x00scene\x00"
_TOKEN = json.dumps(_PLACEHOLDER)


def _normalise(value: Any) -> Any:
    # As renderer.cache_key: -0.0 becomes 0.0, tuples become lists.
    if isinstance(value, float):
        return value + 0.0
    if isinstance(value, dict):
        return {k: _normalise(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_normalise(v) for v in value]
    return value


def _canonical(value: Any) -> str:
    return json.dumps(_normalise(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


class SceneKeys:
    """`key(req)` equals cache_key(req.model_copy(update={"scene": scene}))."""

    def __init__(self, scene: Scene) -> None:
        self._scene = _canonical(scene.model_dump(mode="json")).encode()

    def key(self, req: RenderRequest) -> str:
        fields = req.model_dump(mode="json", exclude={"scene"})
        fields["scene"] = _PLACEHOLDER
        before, after = _canonical(fields).split(_TOKEN, 1)
        digest = hashlib.sha256(f"{CONVENTIONS_VERSION}\n{before}".encode())
        digest.update(self._scene)
        digest.update(after.encode())
        return digest.hexdigest()
