"""Test-only render hooks, loaded at start-up by every Python process whose PYTHONPATH holds
this directory (tests/hooks/__init__.py puts it there, with the variables, for the servers,
workers and pools the tests start; their render processes inherit both):

- CPTEST_RENDER_DELAY_S: each render sleeps this long first, so renders overlap or can be
  killed midway;
- CPTEST_RENDER_HOLD_FILE: each render first waits until this file exists (the test that
  created the process releases it), so a render lasts until the test has done its part;
- CPTEST_RENDER_DELAY_MIN_SIZE: only renders of at least this face size are delayed;
- CPTEST_KILL_ON_EXPOSURE: a render of a request with this exposure SIGKILLs its process;
- CPTEST_BROKEN_AFTER: every render after this many in a process raises (a GL context gone bad).

They wrap renderer.pipeline.render_request, which the local pool's worker and the Celery
task call for every render, as the module is imported. A process's first render is left
alone: it is the shader warm-up each worker process makes before it reports ready.
"""

from __future__ import annotations

import functools
import importlib.abc
import importlib.machinery
import os
import signal
import sys
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

TARGET = "renderer.pipeline"


def _number(name: str) -> float | None:
    text = os.environ.get(name)
    return float(text) if text else None


def _wrap(module: ModuleType) -> None:
    render = module.render_request
    delay_s = _number("CPTEST_RENDER_DELAY_S") or 0.0
    min_size = _number("CPTEST_RENDER_DELAY_MIN_SIZE") or 0
    kill_on = _number("CPTEST_KILL_ON_EXPOSURE")
    broken_after = int(_number("CPTEST_BROKEN_AFTER") or 0)
    hold_file = os.environ.get("CPTEST_RENDER_HOLD_FILE")
    served = -1  # the warm-up is not counted

    @functools.wraps(render)
    def render_request(req: Any, *args: Any, **kwargs: Any) -> Any:
        nonlocal served
        served += 1
        if served:
            while hold_file and not os.path.exists(hold_file):
                time.sleep(0.01)
            if delay_s and req.size >= min_size:
                time.sleep(delay_s)
            if kill_on is not None and req.exposure == kill_on:
                os.kill(os.getpid(), signal.SIGKILL)
            if broken_after and served > broken_after:
                raise RuntimeError("this worker is broken (CPTEST_BROKEN_AFTER)")
        return render(req, *args, **kwargs)

    module.render_request = render_request


class _Loader(importlib.abc.Loader):
    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self.inner.create_module(spec)  # type: ignore[no-any-return]

    def exec_module(self, module: ModuleType) -> None:
        self.inner.exec_module(module)
        _wrap(module)


class _Finder(importlib.abc.MetaPathFinder):
    """Finds renderer.pipeline as the other finders do, and wraps its loader."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != TARGET:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None and spec.loader is not None:
                spec.loader = _Loader(spec.loader)
                return spec
        return None


if any(name.startswith("CPTEST_") for name in os.environ):
    sys.meta_path.insert(0, _Finder())
