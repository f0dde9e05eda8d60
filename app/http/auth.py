"""Optional API keys: `Authorization: Bearer <key>` on POST (and batch) routes.

Keys are compared as sha256 digests with hmac.compare_digest against every configured key,
so neither the length nor the position of a match shows in the timing. Keys are SecretStr
in the settings and are never logged.
"""

from __future__ import annotations

import hashlib
import hmac
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import SecretStr

# auto_error=False: we raise our own problem+json 401; the scheme still documents the header.
bearer_scheme = HTTPBearer(
    auto_error=False,
    scheme_name="ApiKey",
    description="Needed on POST routes when the server sets CUBEPROBE_API_KEYS "
    "(and on reads too with CUBEPROBE_PROTECT_READS).",
)


class Unauthorized(Exception):
    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.headers = {"WWW-Authenticate": 'Bearer realm="cubeprobe"'}


def _digest(value: str) -> bytes:
    return hashlib.sha256(value.encode()).digest()


class ApiKeys:
    def __init__(self, keys: list[SecretStr], protect_reads: bool = False) -> None:
        self._digests = [_digest(k.get_secret_value()) for k in keys]
        self.protect_reads = protect_reads and bool(self._digests)

    @property
    def enabled(self) -> bool:
        return bool(self._digests)

    def check(self, token: str | None) -> None:
        if not self._digests:
            return
        if not token:
            raise Unauthorized("this route needs an 'Authorization: Bearer <key>' header")
        given = _digest(token)
        ok = False
        for digest in self._digests:  # no early exit
            ok |= hmac.compare_digest(given, digest)
        if not ok:
            raise Unauthorized("the API key is not valid")


Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)]


# async: no I/O here, and a sync dependency would cost a thread-pool hop per request.
async def require_key(request: Request, credentials: Credentials) -> None:
    """Dependency for routes that render or start work (POST, batches)."""
    keys: ApiKeys = request.app.state.ctx.api_keys
    keys.check(credentials.credentials if credentials else _raw_token(request))


async def require_read_key(request: Request) -> None:
    """Dependency for reads of stored results: open unless CUBEPROBE_PROTECT_READS."""
    keys: ApiKeys = request.app.state.ctx.api_keys
    if keys.protect_reads:
        keys.check(_raw_token(request))


def _raw_token(request: Request) -> str | None:
    scheme, _, token = request.headers.get("authorization", "").partition(" ")
    if scheme.lower() != "bearer":
        return None
    return token.strip() or None
