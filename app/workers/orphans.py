"""Helper processes end with the server that started them.

A ProcessPoolExecutor's children (the upload inspectors, the big-body validators) block on
their call queue, whose write end each child holds too: when the server dies without
shutting the pool down (SIGKILL, the OOM killer, a crash) they never see EOF and live on,
one idle interpreter each, for as long as the machine runs. The local render workers need
none of this: their pipe's far end is the server's alone.
"""

from __future__ import annotations

import os
import threading
import time

from ..child_logs import capture_stderr

_POLL_S = 1.0


def exit_with_parent() -> None:
    """ProcessPoolExecutor initializer: leave when the parent process is gone (the child is
    then re-parented, so its parent pid changes). Polling works on Linux and macOS alike."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_POLL_S)
        os._exit(0)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def helper_process_init() -> None:
    """ProcessPoolExecutor initializer of the validators and upload inspectors."""
    exit_with_parent()
    capture_stderr("validator")
