"""What a test does when something the suite needs is not installed: it fails and names the
set-up step that installs it. It never skips (README "Quick start": `make test` installs all)."""

from __future__ import annotations

import importlib
import shutil
from pathlib import Path
from types import ModuleType
from typing import NoReturn

import pytest

TEST_DEPS = "run `make test-deps`"


def missing(what: str, step: str = TEST_DEPS) -> NoReturn:
    pytest.fail(f"{what} is missing: {step}", pytrace=False)


def need_module(name: str, step: str = TEST_DEPS) -> ModuleType:
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        missing(f"Python package {name!r} ({exc})", step)


def need_program(name: str, step: str = TEST_DEPS) -> str:
    path = shutil.which(name)
    if path is None:
        missing(f"program {name!r} on PATH", step)
    return path


def need_dir(path: Path, step: str) -> Path:
    if not path.is_dir():
        missing(f"directory {path}", step)
    return path
