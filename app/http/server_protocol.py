"""uvicorn's HTTP/1.1 protocol with the two limits it lacks: a deadline for a new
connection's request head, and a bound on the head's size (llhttp has none).

uvicorn has no deadline for a request head (its keep-alive timer is cancelled by the first
byte received), so a client that connects and then sends its headers slowly, or never, held
the connection for ever. Here a head timer runs from the connection (or from the first byte
of a later request on it) until the headers are complete; past it the connection is closed.
"""

from __future__ import annotations

import asyncio

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

_LINGER_S = 1.0
_TOO_LARGE = (
    b"HTTP/1.1 431 Request Header Fields Too Large\r\n"
    b"content-type: application/problem+json\r\nconnection: close\r\ncontent-length: %d\r\n\r\n"
)
_TOO_LARGE_BODY = (
    b'{"type":"urn:cubeprobe:problem:headers-too-large","title":"Request header fields too '
    b'large","status":431,"detail":"the request head exceeds CUBEPROBE_MAX_HEADER_BYTES"}'
)


def protocol_class(header_timeout_s: float, max_header_bytes: int) -> type[HttpToolsProtocol]:
    class LimitedHttpToolsProtocol(HttpToolsProtocol):
        _head_bytes = 0
        _refused = False
        _head_timer: asyncio.TimerHandle | None = None

        def _arm(self) -> None:
            if self._head_timer is None:
                self._head_timer = self.loop.call_later(header_timeout_s, self._head_too_slow)

        def _disarm(self) -> None:
            if self._head_timer is not None:
                self._head_timer.cancel()
                self._head_timer = None

        def _head_too_slow(self) -> None:
            self._head_timer = None
            if not self.transport.is_closing():
                self.transport.close()

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._arm()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

        def on_message_begin(self) -> None:
            self._head_bytes = 0
            self._arm()
            super().on_message_begin()

        def on_headers_complete(self) -> None:
            self._disarm()
            if not self._refused:
                super().on_headers_complete()

        def on_url(self, url: bytes) -> None:
            self._count(len(url))
            if not self._refused:
                super().on_url(url)

        def on_header(self, name: bytes, value: bytes) -> None:
            self._count(len(name) + len(value) + 4)
            if not self._refused:
                super().on_header(name, value)

        def data_received(self, data: bytes) -> None:
            if not self._refused:  # after a 431 the rest is read and dropped
                super().data_received(data)

        def _count(self, n: int) -> None:
            self._head_bytes += n
            if self._head_bytes > max_header_bytes and not self._refused:
                self._refused = True
                self._disarm()
                self.transport.write(_TOO_LARGE % len(_TOO_LARGE_BODY) + _TOO_LARGE_BODY)
                # Closing at once, with the client's input unread, would send a reset that
                # can destroy the 431 in flight: give the client a moment to read it.
                self.loop.call_later(_LINGER_S, self.transport.close)

    return LimitedHttpToolsProtocol
