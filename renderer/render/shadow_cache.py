"""Shadow atlases kept between renders: a map does not depend on the probe position, so
every probe of a scene in this process (a second request, a batch grid, the bounce probes
of a chain) reuses the one drawn first.

What an atlas depends on is its key: the scene's casters (the request's objects, the glTF
scene's id and index), the lights the render uses (the file's included, each with its
`shadows`), `shadow_map_size`, and the one thing of the geometry that follows the eye: which
closed objects are seen from outside (their triangles are drawn with back faces culled
into a directional tile). The draw order also follows the eye, but a depth-only draw with
a `<` test keeps the minimum of every texel's fragments whatever the order. Background,
ambient, materials of the request's objects, sky light and bounces are not in it: no map
reads them.

Bounded in bytes, least recently used first out; an evicted atlas's target goes back to the
renderer's pool of targets (allocating one costs about as much as drawing it on llvmpipe).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict, deque
from collections.abc import Callable
from typing import Any, Literal

from ..cache_key import canonical_dumps
from ..request import RenderRequest
from .geometry import SceneGeometry
from .gl_cache import GLCache
from .shadows import ShadowAtlas

MAX_SHADOW_MAP_BYTES = 256 << 20  # 32-bit depth: five atlases of a sun and a point at 1024
_MEMO_SIZE = 32
# id(scene.objects) -> (the list, digest): a bounce request's scene shares its objects list.
_memo: OrderedDict[int, tuple[Any, str]] = OrderedDict()


def _objects_digest(objects: list[Any]) -> str:
    hit = _memo.get(id(objects))
    if hit is not None and hit[0] is objects:
        _memo.move_to_end(id(objects))
        return hit[1]
    text = canonical_dumps([obj.model_dump(mode="json") for obj in objects])
    digest = hashlib.sha256(text.encode()).hexdigest()
    _memo[id(objects)] = (objects, digest)
    while len(_memo) > _MEMO_SIZE:
        _memo.popitem(last=False)
    return digest


def map_key(req: RenderRequest, geometry: SceneGeometry, lights: list[Any]) -> str:
    """What the shadow atlas of `req` with `lights` depends on (the module docstring)."""
    scene, ref = req.scene, req.scene.gltf
    payload = {
        "objects": _objects_digest(scene.objects),
        "gltf": None if ref is None else [ref.id, ref.scene],
        "lights": [light.model_dump(mode="json") for light in lights],
        "shadow_map_size": scene.shadow_map_size,
        "one_sided": sorted(geometry.one_sided_objects),
    }
    return hashlib.sha256(canonical_dumps(payload).encode()).hexdigest()


class _Kept:
    """A cached atlas; released, its target goes back to the pool (or is released)."""

    def __init__(self, atlas: ShadowAtlas, pool: GLCache) -> None:
        self.atlas, self.pool = atlas, pool

    def release(self) -> None:
        size, target = self.atlas.plan.size, (self.atlas.texture, self.atlas.fbo)
        if size in self.pool.items:
            for obj in reversed(target):
                obj.release()
        else:
            self.pool.get(size, lambda: target, nbytes=4 * size[0] * size[1])


class ShadowMaps:
    """The renderer's atlases by map_key, and `history`: (key, "hit" | "miss") of every
    lookup, newest last, for tests and benches."""

    def __init__(self, pool: GLCache, max_bytes: int = MAX_SHADOW_MAP_BYTES) -> None:
        self.pool = pool  # the renderer's reusable targets, by atlas size
        self.items = GLCache(capacity=1 << 30, max_bytes=max_bytes, keep=1)
        self.history: deque[tuple[str, Literal["hit", "miss"]]] = deque(maxlen=256)

    def find(self, key: str) -> ShadowAtlas | None:
        entry = self.items.items.get(key)
        self.history.append((key, "miss" if entry is None else "hit"))
        if entry is None:
            return None
        self.items.get(key, lambda: ())  # most recently used
        kept: _Kept = entry[0]
        return kept.atlas

    def target(self, size: tuple[int, int], make: Callable[[], tuple[Any, ...]]) -> Any:
        """A target for a new atlas of `size`: a pooled one, else `make()`."""
        return self.pool.pop(size) or make()

    def keep(self, key: str, atlas: ShadowAtlas) -> None:
        w, h = atlas.plan.size
        self.items.get(key, lambda: (_Kept(atlas, self.pool),), nbytes=4 * w * h)

    def trim(self) -> None:
        self.items.trim()

    def clear(self) -> None:
        self.items.clear()
