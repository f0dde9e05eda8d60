"""The test-only render hooks (sitecustomize.py beside this file) as the fixtures use them:
a fixture's `test_<name>=value` argument becomes the variable CPTEST_<NAME>, and this
directory goes first on the PYTHONPATH of the process it starts."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

HOOKS_DIR = str(Path(__file__).resolve().parent)
NAMES = (
    "render_delay_s",
    "render_delay_min_size",
    "render_hold_file",
    "kill_on_exposure",
    "broken_after",
)


def split_hooks(settings: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """(the real settings, the CPTEST_ variables) of a fixture's keyword arguments."""
    real = {k: v for k, v in settings.items() if not k.startswith("test_")}
    hooks = {}
    for name, value in settings.items():
        if name.startswith("test_"):
            if name[5:] not in NAMES:
                raise TypeError(f"no test hook {name!r} (tests/hooks/sitecustomize.py)")
            hooks[f"CPTEST_{name[5:].upper()}"] = str(value)
    return real, hooks


def hook_env(env: Mapping[str, str], hooks: Mapping[str, str]) -> dict[str, str]:
    """`env` with `hooks` set and this directory first on PYTHONPATH."""
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != HOOKS_DIR]
    clean = {k: v for k, v in env.items() if not k.startswith("CPTEST_")}
    return {**clean, **hooks, "PYTHONPATH": os.pathsep.join([HOOKS_DIR, *paths])}


@contextmanager
def hooks_in_environ(hooks: Mapping[str, str]) -> Iterator[None]:
    """The CPTEST_ variables `hooks` for the processes this process spawns meanwhile (the
    workers of an in-process pool)."""
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(hook_env(saved, hooks))
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)
