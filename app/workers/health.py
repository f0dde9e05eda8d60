"""Telling a sick worker from bad requests: a trivial probe render, and how a process ended."""

from __future__ import annotations

import signal
from multiprocessing.connection import Connection

from renderer.request import RenderRequest


def renders_a_probe(conn: Connection | None, deadline_s: float) -> bool:
    """Whether the worker still renders a trivial probe: a client repeating a request that
    always fails must not make us replace a healthy worker."""
    if conn is None:
        return False
    try:
        conn.send(RenderRequest(size=2))
        if not conn.poll(deadline_s):
            return False
        if conn.recv()[0] != "ok":
            return False
        conn.recv_bytes()
        return True
    except (EOFError, OSError):
        return False


def describe_exit(code: int | None) -> str:
    """'killed by signal SIGKILL', 'exit code 1', or 'still running' for an unreaped one."""
    if code is None:
        return "exit status unknown: still running"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = str(-code)
        return f"killed by signal {name}"
    return f"exit code {code}"
