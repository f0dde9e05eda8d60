"""Cache key: sha256 over the conventions version and the canonical request JSON, so
requests that mean the same thing (key order, 1 vs 1.0, omitted defaults) share a key."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from .conventions import CONVENTIONS_VERSION
from .request import RenderRequest


def canonical_dumps(value: Any) -> str:
    """Sorted keys, no spaces, -0.0 folded into 0.0, tuples as lists."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    # -0.0 means 0.0. Folding the token in the text, not each float beforehand, keeps a big
    # mesh from costing a Python-level walk: only number tokens can match, since a
    # request's strings are keys and enum values, and a number ends at , ] or }.
    for end in ",]}":
        text = text.replace(f"-0.0{end}", f"0.0{end}")
    return "0.0" if text == "-0.0" else text


# Fields added after keys were first handed out, left out of the canonical text while they
# hold their default, so every key of a request that does not use them stays as it was.
LATER_FIELDS: tuple[tuple[tuple[str, ...], Any], ...] = (
    (("scene", "gltf"), None),
    (("scene", "gltf", "variant"), None),
    (("filter",), "none"),
)


def drop_later_defaults(data: dict[str, Any], root: tuple[str, ...] = ()) -> dict[str, Any]:
    """In place: remove the LATER_FIELDS under `root` (the path `data` sits at) that hold
    their default."""
    for path, default in LATER_FIELDS:
        if path[: len(root)] != root or len(path) == len(root):
            continue
        parent: Any = data
        for part in path[len(root) : -1]:
            parent = parent.get(part) if isinstance(parent, dict) else None
        if isinstance(parent, dict) and parent.get(path[-1], default) == default:
            parent.pop(path[-1], None)
    return data


def canonical_json(req: RenderRequest) -> str:
    """Sorted-key JSON of the validated request with every default filled in (but for
    LATER_FIELDS at their default)."""
    return canonical_dumps(drop_later_defaults(req.model_dump(mode="json")))


def key_prefix() -> str:
    """What the hashed payload starts with, before the canonical JSON."""
    return f"{CONVENTIONS_VERSION}\n"


def cache_key(req: RenderRequest) -> str:
    payload = f"{key_prefix()}{canonical_json(req)}".encode()
    return hashlib.sha256(payload).hexdigest()
