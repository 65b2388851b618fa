"""A corpus of malformed and hostile messages: each gets a clear one-line error (or is
dropped), and the service goes on serving everyone else."""

from __future__ import annotations

import asyncio
import json
import socket
import time

import httpx
import pytest
from service_support import PANORAMA, join, running, wait_for
from websockets.sync.client import connect

from camplan.service.app import ServiceConfig
from camplan.service.drivers import SimulatedCamera
from camplan.service.validate import Limits, RateLimiter

GOOD = [100, 100, 300, 250]

# (what, method, path, raw body, headers key, expected status, expected error prefix)
HTTP_CORPUS = [
    ("not JSON", "/requests", b"rect=1,2,3,4", "own", 400, "body: not valid JSON"),
    ("truncated JSON", "/requests", b'{"rect": [1, 2', "own", 400, "body: not valid JSON"),
    ("JSON array", "/requests", b"[1, 2, 3, 4]", "own", 400, "body: expected a JSON object"),
    ("JSON string", "/requests", b'"hello"', "own", 400, "body: expected a JSON object"),
    ("no rect", "/requests", b"{}", "own", 400, "rect: expected"),
    ("NaN literal", "/requests", b'{"rect": [NaN, 1, 2, 3]}', "own", 400,
     "body: not valid JSON"),
    ("Infinity literal", "/requests", b'{"rect": [1, 1, Infinity, 3]}', "own", 400,
     "body: not valid JSON"),
    ("overflow to inf", "/requests", b'{"rect": [1e999, 1, 2, 3]}', "own", 400,
     "rect[0]: must be finite"),
    ("strings", "/requests", b'{"rect": ["1", "2", "3", "4"]}', "own", 400,
     "rect[0]: expected a number"),
    ("booleans", "/requests", b'{"rect": [true, 1, 200, 300]}', "own", 400,
     "rect[0]: expected a number"),
    ("three numbers", "/requests", b'{"rect": [1, 2, 3]}', "own", 400, "rect: expected"),
    ("rect as object", "/requests", b'{"rect": {"x0": 1}}', "own", 400, "rect: expected"),
    ("inverted", "/requests", b'{"rect": [300, 100, 100, 250]}', "own", 400,
     "rect: needs x1 > x0"),
    ("outside", "/requests", b'{"rect": [5000, 5000, 6000, 6000]}', "own", 400,
     "rect: outside the panorama"),
    ("negative outside", "/requests", b'{"rect": [-900, -900, -100, -100]}', "own", 400,
     "rect: outside the panorama"),
    ("too small", "/requests", b'{"rect": [10, 10, 11, 11]}', "own", 400,
     "rect: smaller than"),
    ("deep nesting", "/requests", b"[" * 1500 + b"]" * 1500, "own", 400,
     "body: not valid JSON"),
    ("huge payload", "/requests", b'{"rect": [1, 2, 3, 4], "chat": "' + b"x" * 1_000_000
     + b'"}', "own", 413, "body: more than the limit"),
    ("chat too long", "/requests", json.dumps({"rect": GOOD, "chat": "x" * 500}).encode(),
     "own", 400, "chat: 500 characters"),
    ("chat not text", "/requests", json.dumps({"rect": GOOD, "chat": 5}).encode(), "own",
     400, "chat: expected a string"),
    ("chat control chars", "/requests", json.dumps({"rect": GOOD, "chat": "a\u0000b"})
     .encode(), "own", 400, "chat: control characters"),
    ("lone surrogate", "/requests", b'{"rect": [100, 100, 300, 250], "chat": "\\ud800"}',
     "own", 400, "chat: control characters"),
    ("no token", "/requests", json.dumps({"rect": GOOD}).encode(), "none", 401,
     "token: missing"),
    ("forged token", "/requests", json.dumps({"rect": GOOD}).encode(), "forged", 401,
     "token: unknown token"),
    ("huge token", "/requests", json.dumps({"rect": GOOD}).encode(), "huge", 401,
     "token: missing or malformed"),
    ("someone else's request", "/requests", None, "own", 403,
     "user: you may edit only your own request"),
    ("someone else's withdrawal", "/requests#delete", None, "own", 403,
     "user: you may edit only your own request"),
    ("empty name", "/join", b'{"name": "   "}', "none", 400, "name: must not be empty"),
    ("name too long", "/join", json.dumps({"name": "n" * 41}).encode(), "none", 400,
     "name: 41 characters"),
    ("name not text", "/join", b'{"name": ["a"]}', "none", 400, "name: expected a string"),
    ("name with newline", "/join", b'{"name": "a\\nb"}', "none", 400,
     "name: control characters"),
    ("vote NaN", "/votes", b'{"x": NaN, "y": 1}', "own", 400, "body: not valid JSON"),
    ("vote overflow", "/votes", b'{"x": -1e999, "y": 1}', "own", 400, "x: must be finite"),
    ("vote outside", "/votes", b'{"x": 400, "y": 10}', "own", 400,
     "x, y: outside the voting image"),
    ("vote strings", "/votes", b'{"x": "1", "y": "2"}', "own", 400, "x: expected a number"),
    ("lying content-length", "/requests#length", b"{}", "own", 413,
     "body: more than the limit"),
]


def lying_post(url: str, raw: bytes, headers: dict) -> httpx.Response:
    """POST whose Content-Length claims far more than it sends (httpx refuses to lie)."""
    host, port = url.removeprefix("http://").split(":")
    lines = ["POST /requests HTTP/1.1", f"Host: {host}", "Content-Length: 99999999",
             "Connection: close", *(f"{k}: {v}" for k, v in headers.items())]
    with socket.create_connection((host, int(port)), timeout=10) as conn:
        conn.sendall(("\r\n".join(lines) + "\r\n\r\n").encode() + raw)
        data = b""
        while chunk := conn.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return httpx.Response(int(head.split()[1]), content=body)


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    config = ServiceConfig(driver=SimulatedCamera(PANORAMA), db_path=tmp / "s.sqlite",
                           panorama=PANORAMA, cycle_seconds=0.3, method="grid")
    with running(config) as url:
        yield url


def test_every_hostile_http_message_gets_a_clear_error(service):
    with httpx.Client(base_url=service) as client:
        victim, victim_headers = join(client, "victim")
        assert client.post("/requests", json={"rect": [800, 200, 1000, 350], "chat": "mine"},
                           headers=victim_headers).status_code == 200
        _, own = join(client, "attacker")
        headers = {"own": own, "none": {}, "forged": {"Authorization": "Bearer " + "A" * 32},
                   "huge": {"Authorization": "Bearer " + "A" * 5000}}
        assert len(HTTP_CORPUS) >= 30
        for what, path, raw, who, status, prefix in HTTP_CORPUS:
            sent = {**headers[who], "Content-Type": "application/json"}
            if raw is None:
                raw = json.dumps({"rect": GOOD, "user": victim["id"]}).encode()
            if path == "/requests#delete":
                reply = client.request("DELETE", "/requests", content=raw, headers=sent)
            elif path == "/requests#length":
                reply = lying_post(service, raw, sent)
            else:
                reply = client.post(path, content=raw, headers=sent)
            assert reply.status_code == status, (what, reply.status_code, reply.text)
            error = reply.json()["error"]
            assert error.startswith(prefix), (what, error)
            assert "\n" not in error and "Traceback" not in error
        for bad in ({"limit": "abc"}, {"limit": "1000000000"}, {"user": "1;DROP TABLE"}):
            reply = client.get("/history", params=bad)
            assert reply.status_code == 400 and ": " in reply.json()["error"]
        # the victim's request is untouched, the service still answers
        mine = [r for r in client.get("/requests").json()["requests"]
                if r["user"] == victim["id"]]
        assert mine[0]["rect"] == [800, 200, 1000, 350] and mine[0]["chat"] == "mine"
        assert client.get("/healthz").json()["ok"]


def test_script_in_a_name_is_data_never_markup(service):
    with httpx.Client(base_url=service) as client:
        name = '<img src=x onerror=alert(1)><script>'
        user, headers = join(client, name)
        assert user["name"] == name  # kept as text: the page renders it with textContent
        client.post("/requests", json={"rect": GOOD, "chat": "<b>hi</b>"}, headers=headers)
        reply = client.get("/requests")
        assert reply.headers["content-type"].startswith("application/json")
        assert "default-src 'self'" in reply.headers["content-security-policy"]
        assert "script-src 'self'" in reply.headers["content-security-policy"]


def test_rate_limit_refuses_a_burst(service):
    async def burst():
        async with httpx.AsyncClient(base_url=service) as client:
            reply = await client.post("/join", json={"name": "spammer"})
            headers = {"Authorization": "Bearer " + reply.json()["token"]}
            return await asyncio.gather(*[client.post("/requests", json={"rect": GOOD},
                                                      headers=headers) for _ in range(60)])

    replies = asyncio.run(burst())
    refused = [r for r in replies if r.status_code == 429]
    assert refused and len(refused) < 60
    assert refused[0].json()["error"].startswith("rate: too many messages")


def test_rate_limiter_buckets():
    now = [0.0]
    limiter = RateLimiter(rate=2.0, burst=3.0, clock=lambda: now[0])
    assert [limiter.allow("a") for _ in range(4)] == [True, True, True, False]
    assert limiter.allow("b")  # per key
    now[0] = 0.5
    assert limiter.allow("a") and not limiter.allow("a")


def test_votes_per_image_are_capped(tmp_path):
    config = ServiceConfig(driver=SimulatedCamera(PANORAMA), db_path=tmp_path / "v.sqlite",
                           panorama=PANORAMA, cycle_seconds=600, method="grid",
                           limits=Limits(max_votes_per_image=3))
    with running(config) as url, httpx.Client(base_url=url) as client:
        _, headers = join(client, "voter")
        codes = [client.post("/votes", json={"x": 5, "y": 5}, headers=headers)
                 for _ in range(5)]
        assert [c.status_code for c in codes] == [200, 200, 200, 429, 429]
        assert codes[-1].json()["error"] == "votes: at most 3 votels per image"


def test_hostile_websocket_messages_and_a_flood(service):
    ws_url = service.replace("http", "ws") + "/ws"
    with httpx.Client(base_url=service) as client:
        _, bystander_headers = join(client, "bystander")
        client.post("/requests", json={"rect": [1200, 100, 1400, 250]},
                    headers=bystander_headers)
        _, flooder = join(client, "flooder")
        token = flooder["Authorization"][7:]
    with connect(ws_url, max_queue=None) as bystander, \
            connect(ws_url, max_queue=None) as attacker:
        def next_error(socket):
            while True:
                message = json.loads(socket.recv(timeout=5))
                if message["type"] == "error":
                    return message["error"]

        hostile = [
            ("not json", "{{{", "body: not valid JSON"),
            ("array", "[]", "body: expected a JSON object"),
            ("unknown type", '{"type": "launch"}', "type: unknown message type"),
            ("no type", '{"rect": [1, 2, 3, 4]}', "type: unknown message type"),
            ("request before auth", json.dumps({"type": "request", "rect": GOOD}),
             "token: send"),
            ("bad token", '{"type": "auth", "token": "nope"}', "token: unknown token"),
            ("token not text", '{"type": "auth", "token": 12}', "token: missing"),
            ("oversize", json.dumps({"type": "request", "chat": "x" * 10000}), "body: "),
            ("binary", b"\x00\x01\x02", "message: binary messages"),
        ]
        for what, message, prefix in hostile:
            attacker.send(message)
            error = next_error(attacker)
            assert error.startswith(prefix), (what, error)
        attacker.send(json.dumps({"type": "auth", "token": token}))
        time.sleep(1.5)  # let the bucket refill after the corpus
        attacker.send(json.dumps({"type": "request", "rect": [float("nan"), 1, 2, 3]})
                      .replace("NaN", "1e999"))
        assert next_error(attacker).startswith("rect[0]: must be finite")
        # 1,000 messages in about a second from one client: most are dropped with one
        # rate error per second; the bystander keeps receiving cycles meanwhile
        start = time.monotonic()
        for i in range(1000):
            attacker.send(json.dumps({"type": "request", "rect": [10 + i % 50, 10, 300, 200]}))
        assert time.monotonic() - start < 60
        errors = 0
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            try:
                message = json.loads(attacker.recv(timeout=0.5))
            except TimeoutError:
                break
            errors += message["type"] == "error" and message["error"].startswith("rate:")
        assert 1 <= errors <= 10
        cycles = set()
        wait_for(lambda: cycles.add(json.loads(bystander.recv(timeout=5)).get("cycle"))
                 or len(cycles - {None}) >= 3, timeout=20, step=0)
    with httpx.Client(base_url=service) as client:
        assert client.get("/healthz").json()["ok"]


def test_connections_are_capped(tmp_path):
    config = ServiceConfig(driver=SimulatedCamera(PANORAMA), db_path=tmp_path / "c.sqlite",
                           panorama=PANORAMA, cycle_seconds=600, method="grid",
                           limits=Limits(max_connections=2))
    with running(config) as url:
        ws_url = url.replace("http", "ws") + "/ws"
        with connect(ws_url, max_queue=None), connect(ws_url, max_queue=None), \
                connect(ws_url, max_queue=None) as third:
            message = json.loads(third.recv(timeout=5))
            assert message == {"type": "error",
                               "error": "connections: the service is full, try again later"}


def test_join_flood_is_refused_last(service):
    # last in the file: it empties this address's join bucket
    with httpx.Client(base_url=service) as client:
        joins = [client.post("/join", json={"name": f"bot{i}"}) for i in range(30)]
        assert joins[0].status_code == 200
        refused = [j for j in joins if j.status_code == 429]
        assert refused and refused[0].json()["error"].startswith("rate: too many joins")
        assert client.get("/healthz").json()["ok"]
