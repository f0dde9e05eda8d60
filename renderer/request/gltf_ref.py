"""The scene's reference to a stored glTF file (POST /scenes)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from .fields import Bool, Strict

SCENE_ID_PATTERN = r"^[0-9a-f]{64}$"


def gltf_short_form(value: Any) -> Any:
    # "gltf": "<id>" is short for {"id": "<id>"}.
    return {"id": value} if isinstance(value, str) else value


class GltfRef(Strict):
    """A stored glTF file (POST /scenes) that the scene adds its own fields to."""

    id: str = Field(
        pattern=SCENE_ID_PATTERN,
        description="Scene id: SHA-256 hex of the uploaded bytes (POST /scenes).",
        examples=["0" * 64],
    )
    scene: Annotated[int, Field(ge=0, strict=True)] | None = Field(
        None, description="Which of the file's scenes; null: its `scene`, else 0.", examples=[None]
    )
    lights: Bool = Field(True, description="Use the file's KHR_lights_punctual lights.")
    shadows: Bool = Field(True, description="The file's lights cast shadows.")
    variant: Annotated[str, Field(min_length=1, max_length=256)] | None = Field(
        None,
        description="A KHR_materials_variants variant, by name: each primitive takes the "
        "material its mappings give that variant (the others keep theirs); null: every "
        "primitive's own material. A name the file does not have is a 422 listing its "
        "variants.",
        examples=["midnight"],
    )
