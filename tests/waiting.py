"""Waiting on a condition, not on the clock: poll a predicate until it holds or a generous
deadline passes (then fail naming what was awaited). The deadline only bounds a hung test;
a loaded machine makes the wait longer, never the test red."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable
from typing import TypeVar

import pytest

T = TypeVar("T")
DEFAULT_S = 60.0


Described = str | Callable[[], str]  # a callable: the message is made when it fails


def _text(what: Described, predicate: object) -> str:
    return (what() if callable(what) else what) or repr(predicate)


def wait_until(
    predicate: Callable[[], T],
    timeout: float = DEFAULT_S,
    what: Described = "",
    interval: float = 0.02,
) -> T:
    """predicate()'s first truthy value; fails after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"waited {timeout:g} s for {_text(what, predicate)}")
        time.sleep(interval)


async def wait_until_async(
    predicate: Callable[[], T | Awaitable[T]],
    timeout: float = DEFAULT_S,
    what: Described = "",
    interval: float = 0.01,
) -> T:
    """As wait_until, in an event loop: the loop keeps running between polls."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if isinstance(value, Awaitable):
            value = await value
        if value:
            return value  # type: ignore[return-value]
        if time.monotonic() > deadline:
            pytest.fail(f"waited {timeout:g} s for {_text(what, predicate)}")
        await asyncio.sleep(interval)
