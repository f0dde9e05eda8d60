"""uvicorn's HTTP/1.1 protocol with the limits it lacks: a deadline for a new connection's
request head, a bound on the head's size (llhttp has none), problem+json answers to framing
errors, and a lingering close.

uvicorn has no deadline for a request head (its keep-alive timer is cancelled by the first
byte received), so a client that connects and then sends its headers slowly, or never, held
the connection for ever. Here a head timer runs from the connection (or from the first byte
of a later request on it) until the headers are complete; past it the connection is closed.

A request refused before its body was read (a declared Content-Length past the limit) is
answered at once; closing the socket then, with the client's body unread, would send a reset
that can destroy the answer in flight. So the close lingers: our side is shut after the
answer, and what the client still sends is read and dropped for a while (or up to a byte
bound) before the socket is closed.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

_LINGER_S = 1.0  # after a 431 or 400, with the head unread
_BODY_LINGER_S = 3.0  # after an answer sent before the body was read
_LINGER_BYTES = 64 << 20


class HeadersTooLarge(Exception):
    def __init__(self) -> None:
        super().__init__("the request head exceeds CUBEPROBE_MAX_HEADER_BYTES")


class MalformedRequest(Exception):
    def __init__(self) -> None:
        super().__init__(
            "the request's framing cannot be parsed (a bad Content-Length, chunk size or "
            "Transfer-Encoding, or both Content-Length and Transfer-Encoding); the "
            "connection is closed"
        )


# The whole HTTP answer (status line, headers, problem+json body) for an exception: the one
# table in errors.py writes it; passed in by the caller, so this module does not import it.
WireAnswer = Callable[[Exception], bytes]


class _LingeringTransport:
    """The real transport, except that close() lingers while a request body is unread."""

    def __init__(self, real: asyncio.Transport, protocol: Any) -> None:
        self._real = real
        self._protocol = protocol
        self.lingering = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def is_closing(self) -> bool:
        return self.lingering or self._real.is_closing()

    def close(self) -> None:
        if self.lingering or self._real.is_closing():
            return
        if self._protocol.body_done or not self._real.can_write_eof():
            self._real.close()
            return
        self.linger(_BODY_LINGER_S)

    def linger(self, seconds: float) -> None:
        """Shut our side once the answer is written, drop what comes, close later."""
        self.lingering = True
        self._real.write_eof()
        self._real.resume_reading()
        self._protocol.loop.call_later(seconds, self._real.close)

    def dropped(self, n: int) -> None:
        self._protocol.lingered_bytes += n
        if self._protocol.lingered_bytes > _LINGER_BYTES:
            self._real.close()


def protocol_class(
    header_timeout_s: float, max_header_bytes: int, answer: WireAnswer
) -> type[HttpToolsProtocol]:
    class LimitedHttpToolsProtocol(HttpToolsProtocol):
        _head_bytes = 0
        _refused = False
        _head_timer: asyncio.TimerHandle | None = None
        body_done = True  # no request, or its body read to the end
        lingered_bytes = 0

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
            self._lingering = _LingeringTransport(transport, self)
            super().connection_made(self._lingering)  # type: ignore[arg-type]
            self._arm()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

        def on_message_begin(self) -> None:
            self._head_bytes = 0
            self.body_done = False
            self._arm()
            super().on_message_begin()

        def on_message_complete(self) -> None:
            self.body_done = True
            super().on_message_complete()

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
            if self._lingering.lingering:  # after the answer the rest is read and dropped
                self._lingering.dropped(len(data))
            elif not self._refused:
                super().data_received(data)

        def send_400_response(self, msg: str) -> None:
            # llhttp refused the framing: answer from the error table, not in plain text.
            self._refuse(MalformedRequest())

        def _count(self, n: int) -> None:
            self._head_bytes += n
            if self._head_bytes > max_header_bytes and not self._refused:
                self._refuse(HeadersTooLarge())

        def _refuse(self, exc: Exception) -> None:
            self._refused = True
            self._disarm()
            if self.transport.is_closing():
                return
            self.transport.write(answer(exc))
            # Give the client a moment to read the answer before the socket closes.
            self._lingering.linger(_LINGER_S)

    return LimitedHttpToolsProtocol
