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


class _Deadline:
    def __init__(self, timeout: float, what: Described, predicate: object) -> None:
        self.end = time.monotonic() + timeout
        self.timeout, self.what, self.predicate = timeout, what, predicate

    def check(self) -> None:
        """Fail the test, naming what was awaited, once the deadline has passed."""
        if time.monotonic() > self.end:
            what = self.what() if callable(self.what) else self.what
            pytest.fail(f"waited {self.timeout:g} s for {what or repr(self.predicate)}")


def wait_until(
    predicate: Callable[[], T],
    timeout: float = DEFAULT_S,
    what: Described = "",
    interval: float = 0.02,
) -> T:
    """predicate()'s first truthy value; fails after `timeout` seconds."""
    deadline = _Deadline(timeout, what, predicate)
    while not (value := predicate()):
        deadline.check()
        time.sleep(interval)
    return value


async def wait_until_async(
    predicate: Callable[[], T | Awaitable[T]],
    timeout: float = DEFAULT_S,
    what: Described = "",
    interval: float = 0.01,
) -> T:
    """As wait_until, in an event loop: the loop keeps running between polls."""
    deadline = _Deadline(timeout, what, predicate)
    while True:
        value = predicate()
        if isinstance(value, Awaitable):
            value = await value
        if value:
            return value
        deadline.check()
        await asyncio.sleep(interval)
