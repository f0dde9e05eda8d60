"""A child process's stdout and stderr as JSON lines.

Libraries in the validators and render workers print to file descriptors 1 and 2 themselves
(libpng's `libpng warning: tEXt: CRC error`, OpenEXR's `Warning: Exception raised reading
pixel data` on stdout, Mesa, a traceback), which would put plain text lines into the service's
JSON log. So a child's fds 1 and 2 become one pipe, and a thread reads it and logs each line
as a JSON record (logger `cubeprobe.child`) on the real stderr; Python warnings go through
logging as well. Nothing in a child writes to stdout on purpose (results go over pipes).
"""

from __future__ import annotations

import atexit
import logging
import os
import sys
import threading

from .logs import JsonFormatter

log = logging.getLogger("cubeprobe.child")
_MAX_LINE = 16 << 10  # one record per line, a runaway line cut into pieces


def capture_stderr(role: str, level: str = "INFO") -> None:
    """In the child, once: fds 1 and 2 into a pipe read by a thread that logs each line as
    JSON on the real stderr."""
    real = os.dup(2)
    read_end, write_end = os.pipe()
    os.dup2(write_end, 1)
    os.dup2(write_end, 2)
    os.close(write_end)
    handler = logging.StreamHandler(os.fdopen(real, "w", buffering=1, encoding="utf-8"))
    handler.setFormatter(JsonFormatter())
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    logging.captureWarnings(True)
    fields = {"role": role, "pid": os.getpid()}

    def pump() -> None:
        with os.fdopen(read_end, "rb") as lines:
            for raw in iter(lambda: lines.readline(_MAX_LINE), b""):
                text = raw.decode("utf-8", "replace").rstrip()
                if text:
                    log.warning("%s", text, extra={"fields": fields})

    thread = threading.Thread(target=pump, name="stderr-to-log", daemon=True)
    thread.start()

    def flush() -> None:  # at exit: the pipe's last lines (a traceback) are logged too
        sys.stdout.flush()
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(real, 2)  # with fd 1 gone too, no write end is left: the pump sees EOF
        os.close(devnull)
        thread.join(timeout=1.0)

    atexit.register(flush)

