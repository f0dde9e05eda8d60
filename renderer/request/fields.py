"""Field types shared by every request model: strict, bounded, finite numbers, and the
model base that forbids unknown fields."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError


def reject_non_numbers(value: Any) -> Any:
    # pydantic's lax mode would turn "2" or true into numbers; a probe request should not.
    if isinstance(value, bool | str | bytes):
        raise PydanticCustomError("number_type", "Input should be a number")
    return value


# Strict floats take JSON integers and floats but not true or "2" (lax mode would), and are
# checked in pydantic's core: a per-number Python validator made a 300k-vertex mesh take
# 1.1 s to validate instead of 0.4 s.
#
# Every float is bounded, so that nothing the renderer derives from it (1/range^2, products
# of intensity, colour and exposure, float32 vertex data) can overflow, underflow to zero or
# lose all precision: a finite value the model accepts always renders.
MAX_COORD = 1e6  # metres: positions, centres, sizes (float32 keeps ~6 cm at 1e6 m)
MIN_LENGTH = 1e-6  # metres: the smallest radius, size, range or near distance
MAX_RADIANCE = 1e6  # colours, emissive, sky and ambient radiance, light intensities
MIN_EXPOSURE, MAX_EXPOSURE = 1e-6, 1e6
Float = Annotated[float, Field(strict=True)]
Int = Annotated[int, BeforeValidator(reject_non_numbers)]  # 2.0 is accepted as 2
Bool = Annotated[bool, Field(strict=True)]  # JSON true/false only: lax mode takes 0, "yes"
Index = Annotated[int, Field(ge=0, strict=True)]  # JSON integers only: there may be millions
Coord = Annotated[Float, Field(ge=-MAX_COORD, le=MAX_COORD)]
NonNeg = Annotated[Float, Field(ge=0, le=MAX_RADIANCE)]
Length = Annotated[Float, Field(ge=MIN_LENGTH, le=MAX_COORD)]
Unit = Annotated[Float, Field(ge=0, le=1)]
# Vectors normalised on input (math.hypot, in float64) take any finite components.
UnitComponent = Float
Vec3 = tuple[Coord, Coord, Coord]
Direction = tuple[UnitComponent, UnitComponent, UnitComponent]
Color = tuple[NonNeg, NonNeg, NonNeg]
Albedo = tuple[Unit, Unit, Unit]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def nonzero(v: tuple[float, ...]) -> tuple[float, ...]:
    n = math.hypot(*v)  # no overflow for huge components, unlike a sum of squares
    if n < 1e-12:
        raise ValueError("must not be the zero vector")
    return tuple(c / n for c in v)
