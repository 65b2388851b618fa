"""The WebSocket side of the service: who is connected, and sending to all of them.

A broadcast serialises the shared part of a message once and splices each client's own part
(their satisfaction, their weight) in front, so a cycle costs one ``json.dumps`` plus one
small one per client. A client that does not take a message within ``send_timeout`` seconds
is dropped rather than allowed to stall everyone else.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
from dataclasses import dataclass, field

from starlette.websockets import WebSocket

from camplan.service.db import User

__all__ = ["Client", "Hub"]

_ids = itertools.count(1)


@dataclass(eq=False)
class Client:
    """One WebSocket connection; ``user`` is set once it authenticated with its token."""

    socket: WebSocket
    user: User | None = None
    id: int = field(default_factory=lambda: next(_ids))
    last_error_at: float = 0.0  # rate-limit errors are reported at most once a second

    @property
    def key(self) -> object:
        """What rate limits count against: the user, else the connection."""
        return ("user", self.user.id) if self.user else ("connection", self.id)


class Hub:
    def __init__(self, send_timeout: float = 2.0) -> None:
        self.clients: set[Client] = set()
        self.send_timeout = send_timeout

    def add(self, client: Client) -> None:
        self.clients.add(client)

    def remove(self, client: Client) -> None:
        self.clients.discard(client)

    async def send(self, client: Client, text: str) -> bool:
        try:
            await asyncio.wait_for(client.socket.send_text(text), self.send_timeout)
            return True
        except Exception:  # closed, broken or too slow: forget it
            self.remove(client)
            try:
                await asyncio.wait_for(client.socket.close(code=1011), 0.5)
            except Exception:
                pass
            return False

    async def send_json(self, client: Client, message: dict) -> bool:
        return await self.send(client, json.dumps(message))

    async def broadcast(self, message: dict, personal=None) -> int:
        """Send ``message`` to every client; ``personal(client)`` may return a dict sent as
        the key ``"you"`` of that client's copy. Clients that fail or do not take it within
        ``send_timeout`` are dropped. Returns how many clients got it."""
        shared = json.dumps(message)
        rest = ", " + shared[1:] if message else "}"
        sends = {}
        for client in list(self.clients):
            own = personal(client) if personal is not None else None
            text = shared if own is None else '{"you": ' + json.dumps(own) + rest
            sends[asyncio.ensure_future(client.socket.send_text(text))] = client
        if not sends:
            return 0
        done, late = await asyncio.wait(sends, timeout=self.send_timeout)
        for task in late:
            task.cancel()
        failed = [sends[t] for t in late] + [sends[t] for t in done if t.exception()]
        for client in failed:
            self.remove(client)
            with contextlib.suppress(Exception):
                await asyncio.wait_for(client.socket.close(code=1011), 0.5)
        return len(sends) - len(failed)
