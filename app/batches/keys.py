"""Cache keys for many requests that share one scene, without re-serialising the scene.

renderer.cache_key hashes the canonical JSON of the whole request; for a batch of 10,000
probes of a large scene that would serialise the scene 10,000 times. The canonical JSON has
sorted keys, so the scene's part is the scene's own canonical JSON: it is serialised once
and spliced in. tests/batches/test_expand.py pins the result to renderer.cache_key.cache_key.
"""

from __future__ import annotations

import hashlib
import json

from renderer.cache_key import LATER_FIELDS, canonical_dumps, key_prefix
from renderer.request import RenderRequest, Scene

_PLACEHOLDER = "\x00scene\x00"
_TOKEN = json.dumps(_PLACEHOLDER)


class SceneKeys:
    """`key(req)` equals cache_key(req.model_copy(update={"scene": scene}))."""

    def __init__(self, scene: Scene) -> None:
        data = scene.model_dump(mode="json")
        # The scene's LATER_FIELDS are left out at their default, as canonical_json does.
        for path, default in LATER_FIELDS:
            if path[0] != "scene":
                continue
            parent = data
            for part in path[1:-1]:
                parent = parent[part]
            if parent.get(path[-1], default) == default:
                parent.pop(path[-1], None)
        self._scene = canonical_dumps(data).encode()

    def key(self, req: RenderRequest) -> str:
        fields = req.model_dump(mode="json", exclude={"scene"})
        fields["scene"] = _PLACEHOLDER
        before, after = canonical_dumps(fields).split(_TOKEN, 1)
        digest = hashlib.sha256(f"{key_prefix()}{before}".encode())
        digest.update(self._scene)
        digest.update(after.encode())
        return digest.hexdigest()
