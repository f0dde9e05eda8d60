"""The body of POST /batches: one scene, shared defaults, and probes listed or on a grid.

Only the envelope is modelled here; each item is validated by renderer.validate exactly like
a POST /cubemap body (expand.py), so the two can never disagree.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from renderer.request import Int, Vec3

Count = Annotated[Int, Field(ge=1)]

_PROBE_EXAMPLE = {"position": [0.0, 1.5, 0.0], "name": "hall-entrance", "exposure": 2.0}


class GridSpec(BaseModel):
    """Probes at every point of a regular grid, x varying fastest, then y, then z."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    min: Vec3 = Field(description="One corner of the grid, metres.", examples=[(-4.0, 0.5, -4.0)])
    max: Vec3 = Field(
        description="The opposite corner (each component >= min's).", examples=[(4.0, 2.5, 4.0)]
    )
    count: tuple[Count, Count, Count] = Field(
        description="Probes along x, y and z; 1 puts the probes midway between min and max.",
        examples=[(3, 2, 2)],
    )


class BatchBody(BaseModel):
    """A batch: `probes` or `grid`, not both."""

    model_config = ConfigDict(extra="forbid")

    scene: dict[str, Any] = Field(
        default_factory=dict,
        description="The scene every probe sees, as in POST /cubemap.",
        examples=[{"objects": [{"type": "sphere", "center": [0, 1, -3]}]}],
    )
    defaults: dict[str, Any] = Field(
        default_factory=dict,
        description="Request fields shared by every probe (all but scene and position).",
        examples=[{"size": 128, "format": "png"}],
    )
    probes: list[dict[str, Any]] | None = Field(
        None,
        description="Each probe: `position`, an optional `name` (letters, digits, . _ -) and "
        "any request fields that override the defaults.",
        examples=[[_PROBE_EXAMPLE]],
    )
    grid: GridSpec | None = Field(None, description="Instead of probes: a grid of positions.")
