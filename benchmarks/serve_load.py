"""Load on `camplan serve` over loopback: N concurrent WebSocket users, each submitting a new
request every motion cycle (at a random moment 20–70 % into it); the cycle's frame-selection
time, the broadcast latency (server stamp → client receipt) and the server's memory →
results/serve_load.md.

    python benchmarks/serve_load.py [--users 100,1000] [--methods auto,grid] [--cycles 4]
                                    [--cycle 3] [--time-limit 600]

The server runs in its own process (real uvicorn, real SQLite in a temporary directory, the
simulated camera on the bundled panorama) with the join limit raised, since every user joins
from 127.0.0.1; the clients run in this process. The first row (fewest users) is the baseline
of the same run. Client and server share the machine, so latency includes the clients' own
parsing of N messages per cycle.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from socket import socket as tcp_socket

import httpx
import numpy as np
import websockets

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import ENVIRONMENTS, markdown_table, write_result

PANORAMA = ENVIRONMENTS / "panorama.jpg"


def serve(port: int, db: str, cycle: float, method: str) -> None:
    """The server process: `camplan serve`'s app with joins unthrottled for the benchmark."""
    import uvicorn

    from camplan.service.app import WS_MAX_SIZE, ServiceConfig, create_app
    from camplan.service.drivers import SimulatedCamera
    from camplan.service.validate import Limits

    config = ServiceConfig(driver=SimulatedCamera(PANORAMA), db_path=db, panorama=PANORAMA,
                           cycle_seconds=cycle, method=method,
                           limits=Limits(join_rate=1e9, join_burst=1e9))
    uvicorn.run(create_app(config), host="127.0.0.1", port=port, log_level="warning",
                ws_max_size=WS_MAX_SIZE, backlog=4096)


def memory_mib(pid: int) -> tuple[float, float]:
    """(current, peak) resident memory of process ``pid`` in MiB."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value.strip()
    return (int(fields["VmRSS"].split()[0]) / 1024, int(fields["VmHWM"].split()[0]) / 1024)


def random_rect(rng: random.Random) -> list[float]:
    x0, y0 = rng.uniform(0, 1450), rng.uniform(0, 520)
    return [x0, y0, x0 + rng.uniform(40, 150), y0 + rng.uniform(30, 80)]


async def run_clients(url: str, users: int, cycles: int, seed: int, deadline: float) -> dict:
    """Join ``users`` users, connect them all, and let each send a request per cycle until
    ``cycles`` cycles that served every user were received by everyone (or the deadline)."""
    gate = asyncio.Semaphore(64)
    async with httpx.AsyncClient(base_url=url, timeout=60) as http:
        async def join(i: int) -> str:
            async with gate:
                reply = await http.post("/join", json={"name": f"user{i}"})
                reply.raise_for_status()
                return reply.json()["token"]

        tokens = await asyncio.gather(*[join(i) for i in range(users)])
    ws_url = url.replace("http", "ws") + "/ws"
    latencies: list[float] = []
    compute: dict[int, float] = {}
    served: dict[int, int] = {}
    methods: set[str] = set()
    done = asyncio.Event()
    full_cycles: set[int] = set()
    finished = [0]

    async def user(i: int, token: str, ready: asyncio.Event) -> None:
        rng = random.Random(seed * 100_003 + i)
        async with gate:
            socket = await websockets.connect(ws_url, max_queue=None, open_timeout=60,
                                              ping_interval=None)
        try:
            await socket.send(json.dumps({"type": "auth", "token": token}))
            await socket.send(json.dumps({"type": "request", "rect": random_rect(rng)}))
            ready.set()
            seen = 0
            async for raw in socket:
                received = time.time()
                message = json.loads(raw)
                if message.get("type") != "state" or message["frame"] is None:
                    continue
                cycle = message["cycle"]
                if message["served"] == users:
                    latencies.append(received - message["sent_at"])
                    compute[cycle] = message["compute_ms"]
                    methods.add(message["frame"]["method"])
                    full_cycles.add(cycle)
                    seen += 1
                served[cycle] = message["served"]
                if seen >= cycles or time.time() > deadline:
                    break
                # people do not all click at the same instant: each sends its next request
                # at a random moment in the middle of the cycle
                delay = rng.uniform(0.2, 0.7) * message["cycle_seconds"]
                pending.add(asyncio.create_task(send_later(socket, delay, random_rect(rng))))
        finally:
            finished[0] += 1
            if finished[0] == users:
                done.set()
            await socket.close()

    pending: set[asyncio.Task] = set()

    async def send_later(socket, delay: float, rect: list[float]) -> None:
        await asyncio.sleep(delay)
        with contextlib.suppress(websockets.ConnectionClosed):
            await socket.send(json.dumps({"type": "request", "rect": rect}))

    readies = [asyncio.Event() for _ in range(users)]
    started = time.time()
    tasks = [asyncio.create_task(user(i, t, readies[i])) for i, t in enumerate(tokens)]
    await asyncio.gather(*[r.wait() for r in readies])
    connected = time.time() - started
    await asyncio.wait_for(asyncio.gather(*tasks), timeout=max(1.0, deadline - time.time()))
    return {"latencies": np.array(latencies), "compute": compute, "connected_s": connected,
            "full_cycles": sorted(full_cycles), "served": served, "methods": sorted(methods)}


def measure(users: int, method: str, cycles: int, cycle: float, seed: int,
            time_limit: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        with tcp_socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
        server = subprocess.Popen([sys.executable, __file__, "--serve", str(port),
                                   "--db", f"{tmp}/load.sqlite", "--cycle", str(cycle),
                                   "--methods", method], env=env)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    httpx.get(url + "/healthz", timeout=2)
                    break
                except httpx.HTTPError:
                    if time.monotonic() > deadline or server.poll() is not None:
                        raise RuntimeError("the server did not start") from None
                    time.sleep(0.2)
            result = asyncio.run(run_clients(url, users, cycles, seed, time.time() + time_limit))
            result["memory"] = memory_mib(server.pid)
            result["health"] = httpx.get(url + "/healthz", timeout=30).json()
        finally:
            server.terminate()
            server.wait(timeout=30)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--users", default="100,1000")
    parser.add_argument("--methods", default="auto,grid")
    parser.add_argument("--cycles", type=int, default=4, help="full cycles measured per row")
    parser.add_argument("--cycle", type=float, default=3.0, help="motion cycle period (s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=600.0,
                        help="seconds for the whole benchmark")
    parser.add_argument("--serve", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--db", help=argparse.SUPPRESS)
    parser.add_argument("--out", default="serve_load.md")
    args = parser.parse_args()
    if args.serve:
        serve(args.serve, args.db, args.cycle, args.methods)
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, min(hard, 65536)), hard))
    load_before = os.getloadavg()
    end = time.monotonic() + args.time_limit
    rows, notes = [], []
    plan = [(int(u), m) for m in args.methods.split(",") for u in args.users.split(",")]
    for users, method in plan:
        budget = end - time.monotonic()
        if budget < 30:
            notes.append(f"skipped {users} users / {method}: out of time")
            continue
        r = measure(users, method, args.cycles, args.cycle, args.seed, budget / 1.5)
        lat = r["latencies"] * 1000
        compute = [r["compute"][c] for c in r["full_cycles"][1:]] or \
            [r["compute"][c] for c in r["full_cycles"]]  # the first may include JIT loading
        ran = ", ".join(r["methods"])
        rows.append([users, method if ran in ("", method) else f"{method} → {ran}",
                     len(r["full_cycles"]), f"{r['connected_s']:.1f}",
                     f"{np.median(compute):.1f}" if compute else "–",
                     f"{max(compute):.1f}" if compute else "–",
                     f"{np.percentile(lat, 50):.0f}" if lat.size else "–",
                     f"{np.percentile(lat, 99):.0f}" if lat.size else "–",
                     f"{r['memory'][0]:.0f}", f"{r['memory'][1]:.0f}",
                     r["health"]["fault"] or "none"])
    load_after = os.getloadavg()
    header = ["users", "method", "full cycles", "connect s", "compute ms (median)",
              "compute ms (max)", "latency p50 ms", "latency p99 ms", "server RSS MiB",
              "peak RSS MiB", "fault"]
    body = (f"Loopback, motion cycle {args.cycle:g} s, each user sends a new random request "
            f"every cycle, at a random moment 20–70 % into it (seed {args.seed}). "
            "\"full cycles\": cycles whose frame served every user; compute = "
            "`FrameSelector.step` time of those cycles "
            "(the first is left out of the median when there are more, it may load numba "
            "caches); latency = client receipt − server stamp of the cycle broadcast, over "
            "every user and full cycle. Goals (issue 15): compute < 100 ms and p99 < 250 ms "
            "at 1,000 users with the default method (auto).\n\n"
            f"Load average (1, 5, 15 min) before: {', '.join(f'{v:.2f}' for v in load_before)};"
            f" after: {', '.join(f'{v:.2f}' for v in load_after)} — a 2-core machine shared "
            "with other jobs.\n\n" + markdown_table(header, rows) +
            ("\n\n" + "\n".join(f"- {n}" for n in notes) if notes else ""))
    write_result(args.out, "`camplan serve` under load", body, __file__)


if __name__ == "__main__":
    main()
