"""Every runtime dependency is bounded both ways, and what is installed is within the bounds
(the meshoptimizer binding is a 0.x alpha: its decoders are used through its public API)."""

from __future__ import annotations

import tomllib
from importlib.metadata import version
from pathlib import Path

from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]


def _requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = [*project["dependencies"], *project["optional-dependencies"]["scale"]]
    return [Requirement(text) for text in names]


def test_runtime_dependencies_have_lower_and_upper_bounds() -> None:
    for req in _requirements():
        ops = {spec.operator for spec in req.specifier}
        assert ">=" in ops and "<" in ops, f"{req}: needs >=lower,<upper"


def test_installed_versions_are_within_the_bounds() -> None:
    for req in _requirements():
        if req.marker is not None and not req.marker.evaluate():
            continue
        installed = version(req.name)
        assert req.specifier.contains(installed, prereleases=True), f"{req.name} {installed}"


def test_meshoptimizer_has_the_public_decoders_we_call() -> None:
    import meshoptimizer

    for name in ("decode_vertex_buffer", "decode_index_buffer", "decode_index_sequence",
                 "decode_filter_oct", "decode_filter_quat", "decode_filter_exp"):  # fmt: skip
        assert callable(getattr(meshoptimizer, name)), name
