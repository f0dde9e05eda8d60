"""Batch body -> items: each item's request is `{**defaults, "scene": scene, "position": ...,
**probe overrides}` and is validated exactly like a POST /cubemap body.

The scene is validated once (with the defaults); each item is then validated without it and
given the validated scene, which is equivalent because no rule spans the scene and the other
fields. Errors are pydantic ValidationErrors located where the offending value was written:
`probes[7].size`, `defaults.format`, `scene.objects[3].radius`, `grid.count[0]`; the first
invalid item rejects the whole batch.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from renderer.limits import RenderLimits
from renderer.request import RenderRequest, Scene, parse_json
from renderer.validate import field_path, triangle_count, validate_request

from ..http.output_guard import estimated_output_bytes
from .errors import BatchOutputTooLarge
from .keys import SceneKeys
from .manifest import NAME_RE, item_meta
from .spec import BatchBody, GridSpec

Loc = tuple[str | int, ...]
MAX_ERRORS = 50  # as app/http/errors.py reports at most
GRID: Loc = ("grid",)
_NOT_DEFAULTS = {
    "scene": "'scene' is set once per batch, beside defaults",
    "position": "'position' is set per probe, not in defaults",
}


@dataclass(frozen=True)
class Item:
    index: int
    name: str | None
    request: dict[str, Any]  # the item's request fields as submitted, scene excluded
    req: RenderRequest  # validated, with the default (empty) scene
    key: str  # cache key of the item with the batch's scene
    meta: dict[str, Any]  # manifest fields (manifest.item_meta)


@dataclass(frozen=True)
class Expanded:
    scene: dict[str, Any]  # as submitted, kept so a resume re-validates the same input
    scene_model: Scene
    items: list[Item]

    def request(self, item: Item) -> RenderRequest:
        return item.req.model_copy(update={"scene": self.scene_model})


def _error(loc: Loc, msg: str, value: Any, kind: str = "value_error") -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError(kind, msg), loc=loc, input=value)


def _fail(errors: list[InitErrorDetails]) -> ValidationError:
    return ValidationError.from_exception_data("BatchRequest", errors[:MAX_ERRORS])


def _relocated(exc: ValidationError, place: Callable[[Loc], Loc]) -> list[InitErrorDetails]:
    """The errors of `exc` with each location rewritten by `place(loc)`."""
    return [
        _error(place(tuple(e["loc"])), e["msg"], e.get("input"), e["type"])
        for e in exc.errors(include_url=False)
    ]


def grid_positions(grid: GridSpec) -> Iterator[tuple[tuple[int, int, int], list[float]]]:
    """(cell, position) for every grid point, x fastest, then y, then z."""
    axes = []
    for lo, hi, n in zip(grid.min, grid.max, grid.count, strict=True):
        if n == 1:
            axes.append([(lo + hi) / 2.0])
        else:
            axes.append([lo + (hi - lo) * i / (n - 1) for i in range(n)])
    for iz, z in enumerate(axes[2]):
        for iy, y in enumerate(axes[1]):
            for ix, x in enumerate(axes[0]):
                yield (ix, iy, iz), [x, y, z]


def _check_envelope(data: Any, max_items: int) -> BatchBody:
    """Structure, counts and the probes/grid choice, before any item is looked at."""
    if not isinstance(data, dict):
        raise _fail([_error((), "the batch must be a JSON object", data)])
    probes = data.get("probes")
    if isinstance(probes, list) and len(probes) > max_items:  # before validating 10^6 dicts
        msg = f"{len(probes)} probes, at most {max_items} (CUBEPROBE_BATCH_MAX_ITEMS)"
        raise _fail([_error(("probes",), msg, len(probes))])
    body = BatchBody.model_validate(data)
    if body.probes is None and body.grid is None:
        raise _fail([_error(("probes",), "give 'probes' (a list) or 'grid'", None)])
    if body.probes is not None and body.grid is not None:
        raise _fail([_error(("grid",), "give 'probes' or 'grid', not both", None)])
    if body.probes is not None and not body.probes:
        raise _fail([_error(("probes",), "a batch needs at least one probe", [])])
    if body.grid is not None:
        errors = [
            _error(("grid", "max", i), "must be at least grid.min's", body.grid.max[i])
            for i in range(3)
            if body.grid.max[i] < body.grid.min[i]
        ]
        nx, ny, nz = body.grid.count
        if nx * ny * nz > max_items:
            msg = f"{nx * ny * nz} probes, at most {max_items} (CUBEPROBE_BATCH_MAX_ITEMS)"
            errors.append(_error(("grid", "count"), msg, [nx, ny, nz]))
        if errors:
            raise _fail(errors)
    for name, msg in _NOT_DEFAULTS.items():
        if name in body.defaults:
            raise _fail([_error(("defaults", name), msg, body.defaults[name])])
    return body


def _validate_base(body: BatchBody, limits: RenderLimits) -> Scene:
    """Validate the scene and the defaults once; their errors name scene.* or defaults.*."""
    try:
        base = validate_request({**body.defaults, "scene": body.scene}, limits)
    except ValidationError as exc:
        raise _fail(
            _relocated(exc, lambda loc: loc if loc[:1] == ("scene",) else ("defaults", *loc))
        ) from None
    return base.scene


def _probe_specs(
    body: BatchBody,
) -> Iterator[tuple[int, dict[str, Any], tuple[int, int, int] | None, Loc]]:
    """(index, probe dict, grid cell, where the probe was written)."""
    if body.grid is not None:
        for index, (cell, position) in enumerate(grid_positions(body.grid)):
            name = "grid-{}-{}-{}".format(*cell)
            yield index, {"position": position, "name": name}, cell, GRID
        return
    for index, probe in enumerate(body.probes or []):
        yield index, probe, None, ("probes", index)


def _item_errors(
    probe: dict[str, Any], place: Loc, defaults: dict[str, Any]
) -> tuple[list[InitErrorDetails], dict[str, Any], str | None]:
    errors = []
    if "position" not in probe:
        errors.append(_error((*place, "position"), "Field required", probe, "missing"))
    if "scene" in probe:
        errors.append(_error((*place, "scene"), "the scene is set once per batch", None))
    name = probe.get("name")
    if name is not None and (not isinstance(name, str) or not NAME_RE.fullmatch(name)):
        msg = "a name is 1-64 letters, digits, '.', '_' or '-', starting with a letter or digit"
        errors.append(_error((*place, "name"), msg, name))
    fields = {k: v for k, v in probe.items() if k != "name"}
    return errors, {**defaults, **fields}, name


def _locator(place: Loc, given: set[str], defaults: dict[str, Any]) -> Callable[[Loc], Loc]:
    """Where an item's error was written: the probe's own field, else the defaults'."""

    def located(loc: Loc) -> Loc:
        top = loc[0] if loc else None
        if place == GRID:
            return ("grid", *loc[1:]) if top == "position" else ("defaults", *loc)
        if top in given or top not in defaults:
            return (*place, *loc)
        return ("defaults", *loc)

    return located


def expand(
    data: Any,
    limits: RenderLimits,
    max_items: int,
    max_output_bytes: int,
    max_item_output_bytes: int | None = None,
) -> Expanded:
    """Validate a batch body (parsed JSON) into its items; raises ValidationError or
    BatchOutputTooLarge naming the offending place."""
    body = _check_envelope(data, max_items)
    scene = _validate_base(body, limits)
    keys = SceneKeys(scene)
    items: list[Item] = []
    total_bytes = 0
    for index, probe, cell, place in _probe_specs(body):
        errors, request, name = _item_errors(probe, place, body.defaults)
        if errors:
            raise _fail(errors)
        located = _locator(place, set(probe) if place != GRID else set(), body.defaults)
        try:
            req = validate_request(request, limits)
        except ValidationError as exc:
            raise _fail(_relocated(exc, located)) from None
        estimate = estimated_output_bytes(req)
        if max_item_output_bytes is not None and estimate > max_item_output_bytes:
            raise BatchOutputTooLarge(
                f"{field_path(located(('size',)))}: the output would be about "
                f"{estimate >> 20} MiB uncompressed, above the limit of "
                f"{max_item_output_bytes >> 20} MiB; ask for a smaller size"
            )
        total_bytes += estimate
        items.append(Item(index, name, request, req, keys.key(req), item_meta(req, cell)))
    if total_bytes > max_output_bytes:
        where = "grid" if body.grid else "probes"
        raise BatchOutputTooLarge(
            f"{where}: the batch's outputs would total about {total_bytes >> 20} MiB "
            f"uncompressed, above the limit of {max_output_bytes >> 20} MiB "
            "(CUBEPROBE_BATCH_MAX_OUTPUT_BYTES); split it"
        )
    return Expanded(body.scene, scene, items)


def item_request(
    request: dict[str, Any], scene: Scene, limits: RenderLimits | None = None
) -> RenderRequest:
    """An item's full request again from what db.py stored (used on resume)."""
    return validate_request(request, limits).model_copy(update={"scene": scene})


def expand_body(
    body: bytes,
    limits: RenderLimits,
    max_items: int,
    max_output_bytes: int,
    max_item_output_bytes: int | None,
) -> tuple[str, Any]:
    """In a validation process (app/validation_pool.py): parse and expand a big batch body.
    ("ok", (scene JSON text, items)), or its failure as data: nothing big travels back (the
    scene goes as the text the database stores, not as objects to unpickle)."""
    from ..validation_pool import encode_failure

    try:
        expanded = expand(parse_json(body), limits, max_items, max_output_bytes,
                          max_item_output_bytes)  # fmt: skip
    except BatchOutputTooLarge as exc:
        return "too-large", str(exc)
    except ValueError as exc:  # ValidationError, InvalidJSON
        return encode_failure(exc)
    # The scene's glTF reference and triangle count let the server check the stored file.
    triangles = sum(triangle_count(obj) for obj in expanded.scene_model.objects)
    return "ok", (json.dumps(expanded.scene), expanded.items, expanded.scene_model.gltf, triangles)
