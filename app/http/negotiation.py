"""Small HTTP header parsers: Accept (file or JSON), If-None-Match and Range."""

from __future__ import annotations

import re


def _media_ranges(accept: str) -> list[tuple[str, float]]:
    out = []
    for part in accept.split(","):
        media, *params = part.split(";")
        q = 1.0
        for param in params:
            name, _, value = param.strip().partition("=")
            if name.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        out.append((media.strip().lower(), q))
    return out


def wants_json(accept: str | None, file_type: str) -> bool:
    """True when the client asks for application/json at least as much as for the file's own
    type (`*/*` alone means the file)."""
    if not accept:
        return False
    ranges = _media_ranges(accept)
    json_q = max((q for media, q in ranges if media == "application/json"), default=0.0)
    if json_q <= 0:
        return False
    family = file_type.split("/", 1)[0] + "/*"
    file_q = max((q for media, q in ranges if media in (file_type, family)), default=0.0)
    return json_q >= file_q


def etag_matches(if_none_match: str | None, key: str, any_ok: bool = False) -> bool:
    """Weak comparison, as If-None-Match uses; `*` matches only when `any_ok`."""
    if not if_none_match:
        return False
    for tag in if_none_match.split(","):
        tag = tag.strip()
        if tag == "*":
            if any_ok:
                return True
            continue
        tag = tag.removeprefix("W/").strip('"')
        if tag == key:
            return True
    return False


class RangeNotSatisfiable(Exception):
    def __init__(self, size: int) -> None:
        super().__init__(f"the range lies outside the {size}-byte file")
        self.headers = {"Content-Range": f"bytes */{size}"}


_DIGITS = re.compile(r"[0-9]+")
_HUGE = 10**18  # past any file size; longer digit strings are read as this, not converted


def _pos(text: str) -> int | None:
    """A 1*DIGIT position of RFC 9110 (no sign, space or '_'), or None when malformed. Any
    number of digits is valid syntax; one too long to convert is past every file's end."""
    if not _DIGITS.fullmatch(text):
        return None
    digits = text.lstrip("0") or "0"
    return _HUGE if len(digits) > 18 else int(digits)


def parse_range(header: str | None, size: int) -> tuple[int, int] | None:
    """(first, last) byte, inclusive, for a single `bytes=` range (RFC 9110 section 14.1.1);
    None to send the whole file: no header, a malformed one (which RFC 9110 says to ignore,
    e.g. `bytes=--1`, `bytes=+1-2`), or several ranges, which a server may ignore.
    RangeNotSatisfiable when the range is valid but starts past the end (or is `-0`)."""
    if not header:
        return None
    unit, _, spec = header.partition("=")
    if unit.strip().lower() != "bytes" or "," in spec:
        return None
    first_s, dash, last_s = spec.strip().partition("-")
    if not dash:
        return None
    if first_s == "":  # suffix: the last N bytes
        n = _pos(last_s)
        if n is None:
            return None
        if n == 0:
            raise RangeNotSatisfiable(size)
        return max(0, size - n), size - 1
    first = _pos(first_s)
    last = _pos(last_s) if last_s else _HUGE  # absent: to the end
    if first is None or last is None or last < first:
        return None  # invalid: ignored
    if first >= size:
        raise RangeNotSatisfiable(size)
    return first, min(last, size - 1)
