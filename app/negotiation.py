"""Small HTTP header parsers: Accept (file or JSON), If-None-Match and Range."""

from __future__ import annotations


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


def parse_range(header: str | None, size: int) -> tuple[int, int] | None:
    """(first, last) byte, inclusive, for a single `bytes=` range; None to send the whole file
    (no header, a malformed one, or several ranges, which RFC 9110 lets a server ignore)."""
    if not header:
        return None
    unit, _, spec = header.partition("=")
    if unit.strip().lower() != "bytes" or "," in spec:
        return None
    first_s, dash, last_s = spec.strip().partition("-")
    if not dash:
        return None
    try:
        if first_s == "":  # suffix: the last N bytes
            n = int(last_s)
            if n <= 0:
                raise RangeNotSatisfiable(size)
            return max(0, size - n), size - 1
        first = int(first_s)
        last = int(last_s) if last_s else size - 1
    except ValueError:
        return None
    if first >= size:
        raise RangeNotSatisfiable(size)
    if last < first:
        return None
    return first, min(last, size - 1)
