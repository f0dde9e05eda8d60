"""Refuse CUBEPROBE_* variables that nothing reads: the settings classes ignore unknown ones,
so a misspelt setting would otherwise be dropped without a word."""

from __future__ import annotations

import difflib
import os
import sys
from collections.abc import Iterable, Mapping

PREFIX = "CUBEPROBE_"

# Read with os.environ, not through a settings class.
READ_DIRECTLY = (
    "CUBEPROBE_GL_BACKEND",  # renderer/render/gl_context.py: egl, or moderngl's default
    "CUBEPROBE_API_KEY",  # app/client.py: the key `cubeprobe render --server` sends
)
# Read by the test suite and the image build (README), which a developer's shell may export.
TOOLING = ("CUBEPROBE_CHROMIUM", "CUBEPROBE_GLTF_SAMPLES", "CUBEPROBE_EXTRAS")


def known_names() -> set[str]:
    """Every CUBEPROBE_ variable the service, its workers or its tools read."""
    from .batches.settings import BatchSettings
    from .settings import ServiceSettings

    fields: Iterable[str] = [*ServiceSettings.model_fields, *BatchSettings.model_fields]
    return {PREFIX + name.upper() for name in fields} | {*READ_DIRECTLY, *TOOLING}


def unknown_settings(environ: Mapping[str, str]) -> list[str]:
    """'CUBEPROBE_WORKRES (closest: CUBEPROBE_WORKERS)' for each unknown CUBEPROBE_ name."""
    known = known_names()
    lines = []
    for name in sorted(environ):
        if name.upper().startswith(PREFIX) and name.upper() not in known:
            closest = difflib.get_close_matches(name.upper(), known, n=1, cutoff=0.0)
            lines.append(f"{name} (closest: {closest[0]})")
    return lines


def refuse_unknown(command: str) -> int:
    """2 (invalid), after a line on stderr for each unknown CUBEPROBE_ variable; 0: none."""
    unknown = unknown_settings(os.environ)
    for line in unknown:
        print(f"cubeprobe {command}: unknown setting {line}", file=sys.stderr)
    return 2 if unknown else 0
