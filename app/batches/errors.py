"""Batch exceptions. app/http/errors.py maps them (and the ValidationErrors expand.py raises) to
problem+json answers; nothing here knows about HTTP."""

from __future__ import annotations

from ..http.output_guard import OutputTooLarge


class BatchNotFound(Exception):
    """No batch with that id in this server's data directory."""


class BatchOutputTooLarge(OutputTooLarge):
    """One item, or the whole batch, would exceed an output limit. A subclass of the single
    request's error, so the answer is the same 422 `output-too-large`, naming the place."""

    def __init__(self, message: str) -> None:
        Exception.__init__(self, message)


class BatchesUnavailable(Exception):
    """The batch database could not be opened (unusable data directory): single requests
    still work, batch routes answer 503 until a restart with a usable directory."""
