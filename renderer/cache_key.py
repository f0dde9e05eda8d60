"""Cache key: sha256 over the conventions version and the canonical request JSON, so
requests that mean the same thing (key order, 1 vs 1.0, omitted defaults) share a key."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from .conventions import CONVENTIONS_VERSION
from .request import RenderRequest


def _normalise(value: Any) -> Any:
    if isinstance(value, float):
        return value + 0.0  # folds -0.0 into 0.0
    if isinstance(value, dict):
        return {k: _normalise(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_normalise(v) for v in value]
    return value


def canonical_dumps(value: Any) -> str:
    """Sorted keys, no spaces, -0.0 folded into 0.0, tuples as lists."""
    return json.dumps(_normalise(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


def canonical_json(req: RenderRequest) -> str:
    """Sorted-key JSON of the validated request with every default filled in."""
    return canonical_dumps(req.model_dump(mode="json"))


def key_prefix() -> str:
    """What the hashed payload starts with, before the canonical JSON."""
    return f"{CONVENTIONS_VERSION}\n"


def cache_key(req: RenderRequest) -> str:
    payload = f"{key_prefix()}{canonical_json(req)}".encode()
    return hashlib.sha256(payload).hexdigest()
