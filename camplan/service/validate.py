"""Every check the service makes on what a client sends, in one place, with one-line errors
``<field>: <problem>`` (`BadInput`) that the app returns as they are.

Limits live in `Limits`; coordinates are panorama pixels (requests) or voting-image units
(votes, `VOTE_EXTENT`).
"""

from __future__ import annotations

import json
import math
import time
import unicodedata
from dataclasses import dataclass

__all__ = ["VOTE_EXTENT", "BadInput", "Limits", "RateLimiter", "parse_json", "parse_name",
           "parse_rect", "parse_text", "parse_vote"]

#: the voting image's coordinate extent (x0, y0, x1, y1): the 4:3 live view, 320 × 240 units
VOTE_EXTENT = (0.0, 0.0, 320.0, 240.0)


class BadInput(ValueError):
    """A client message was refused; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Limits:
    """What one client may send. Sizes in bytes or characters; rates in messages/second."""

    max_body: int = 4096            # bytes of one HTTP body or WebSocket message
    max_name: int = 40              # characters of a user name
    max_chat: int = 200             # characters of a chat line
    max_users: int = 10_000         # users the service accepts in total
    max_connections: int = 5_000    # WebSocket connections open at once
    max_votes_per_image: int = 50   # votels one user may click on one voting image
    min_rect: float = 4.0           # smallest request side, px
    rate: float = 10.0              # sustained messages/s per user (or per connection)
    burst: float = 20.0             # messages a client may send at once
    join_rate: float = 2.0          # joins/s per client address
    join_burst: float = 10.0


def parse_json(raw: bytes | str, limits: Limits) -> dict:
    """The JSON object in ``raw``; `BadInput` when it is too big, not JSON or not an object."""
    if len(raw) > limits.max_body:
        raise BadInput(f"body: {len(raw)} bytes, more than the limit of {limits.max_body}", 413)
    try:
        value = json.loads(raw, parse_constant=_refuse_constant)
    except (ValueError, RecursionError) as error:
        message = str(error).splitlines()[0] if str(error) else "not valid JSON"
        raise BadInput(f"body: not valid JSON ({message})") from None
    if not isinstance(value, dict):
        raise BadInput("body: expected a JSON object")
    return value


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number")


def _number(value, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BadInput(f"{field}: expected a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise BadInput(f"{field}: must be finite")
    return value


def parse_rect(value, width: float, height: float,
               limits: Limits) -> tuple[float, float, float, float]:
    """A requested rectangle [x0, y0, x1, y1] (panorama px), clipped to the panorama.

    Refused when malformed, empty, entirely outside the panorama, or under ``min_rect``
    once clipped."""
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise BadInput("rect: expected [x0, y0, x1, y1]")
    x0, y0, x1, y1 = (_number(v, f"rect[{i}]") for i, v in enumerate(value))
    if not (x1 > x0 and y1 > y0):
        raise BadInput("rect: needs x1 > x0 and y1 > y0")
    cx0, cy0 = max(x0, 0.0), max(y0, 0.0)
    cx1, cy1 = min(x1, float(width)), min(y1, float(height))
    if cx1 <= cx0 or cy1 <= cy0:
        raise BadInput(f"rect: outside the panorama (0, 0, {width}, {height})")
    if cx1 - cx0 < limits.min_rect or cy1 - cy0 < limits.min_rect:
        raise BadInput(f"rect: smaller than {limits.min_rect} px inside the panorama")
    return cx0, cy0, cx1, cy1


def parse_text(value, field: str, limit: int, *, required: bool = False) -> str:
    """A name or chat line: a string of at most ``limit`` characters, control characters
    refused, surrounding space trimmed. HTML is kept as text — the page never parses it."""
    if value is None and not required:
        return ""
    if not isinstance(value, str):
        raise BadInput(f"{field}: expected a string")
    text = value.strip()
    if required and not text:
        raise BadInput(f"{field}: must not be empty")
    if len(text) > limit:
        raise BadInput(f"{field}: {len(text)} characters, more than the limit of {limit}")
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co") for ch in text):
        raise BadInput(f"{field}: control characters are not allowed")
    return text


def parse_name(value, limits: Limits) -> str:
    return parse_text(value, "name", limits.max_name, required=True)


def parse_vote(body: dict) -> tuple[float, float]:
    """A votel (x, y) in voting-image units, inside `VOTE_EXTENT`."""
    x, y = _number(body.get("x"), "x"), _number(body.get("y"), "y")
    x0, y0, x1, y1 = VOTE_EXTENT
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise BadInput(f"x, y: outside the voting image {VOTE_EXTENT}")
    return x, y


class RateLimiter:
    """Token buckets by key: ``burst`` messages at once, refilled at ``rate`` per second."""

    def __init__(self, rate: float, burst: float, clock=time.monotonic) -> None:
        self.rate, self.burst, self._clock = float(rate), float(burst), clock
        self._buckets: dict[object, tuple[float, float]] = {}

    def allow(self, key: object) -> bool:
        now = self._clock()
        tokens, since = self._buckets.get(key, (self.burst, now))
        tokens = min(self.burst, tokens + (now - since) * self.rate)
        if tokens < 1.0:
            self._buckets[key] = (tokens, now)
            return False
        self._buckets[key] = (tokens - 1.0, now)
        if len(self._buckets) > 100_000:  # forget idle keys rather than grow without bound
            self._buckets = {k: v for k, v in self._buckets.items() if now - v[1] < 60}
        return True

    def check(self, key: object, what: str = "messages") -> None:
        if not self.allow(key):
            raise BadInput(f"rate: too many {what} (limit {self.rate:g}/s, burst "
                           f"{self.burst:g})", 429)
