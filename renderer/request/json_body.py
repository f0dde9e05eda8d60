"""The one JSON parser of request bodies and request files."""

from __future__ import annotations

from typing import Any

import pydantic_core


class InvalidJSON(ValueError):
    """The bytes are not a JSON text (RFC 8259): syntax, encoding, NaN or Infinity."""


def parse_json(body: bytes | str) -> Any:
    """The one JSON parser of every request body and request file: UTF-8 only (a BOM or a
    UTF-16/32 text is refused, not guessed). NaN and Infinity literals are read as floats so
    that the models refuse them naming the field (every number must be finite), as they
    refuse 1e400."""
    if isinstance(body, bytes):
        if body.startswith(b"\xef\xbb\xbf"):
            raise InvalidJSON("a byte-order mark is not allowed: send UTF-8 without one")
        if body[:2] in (b"\xff\xfe", b"\xfe\xff") or b"\x00" in body[:4]:
            raise InvalidJSON("the body must be UTF-8 (this looks like UTF-16 or UTF-32)")
    try:
        return pydantic_core.from_json(body, allow_inf_nan=True)
    except ValueError as exc:
        raise InvalidJSON(str(exc)) from None
