"""Many observing consoles in one process of their own: the load of ``bench service --observers``.

Run as ``python -m app.bench.observer_load URL COUNT PER_TOKEN`` with one session token per
line on standard input (then an empty line): ``COUNT`` websockets, ``PER_TOKEN`` on each
token in turn, that read every message, as consoles that only watch; asyncio keeps
hundreds of them in one thread, so that the load generator takes one core at most, not one
thread per socket. It prints
``ready OPEN REFUSED`` once every socket has opened or been refused, then, when standard
input closes, one JSON line of what the sockets received and closes them all.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
import time

from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed


class ObserverSocket:
    """One observer: counts the states it receives and how its connection ended."""

    def __init__(self) -> None:
        self.states = 0
        self.close_code: int | None = None
        self.close_reason = ""
        self.ws: ClientConnection | None = None

    async def run(self, url: str, token: str, opened: asyncio.Event) -> None:
        """Connect, then read until the connection closes (``opened`` set either way)."""
        try:
            self.ws = await connect(
                url, additional_headers={"Authorization": f"Bearer {token}"}, open_timeout=30
            )
        except Exception as error:  # refused at the handshake
            self.close_code, self.close_reason = -1, str(error)
            opened.set()
            return
        opened.set()
        try:
            async for text in self.ws:
                if '"type":"state"' in text[:40]:
                    self.states += 1
        except ConnectionClosed:
            pass
        self.close_code = self.ws.close_code
        self.close_reason = self.ws.close_reason or ""


async def _main(url: str, count: int, per_token: int, tokens: list[str]) -> None:
    observers = [ObserverSocket() for _ in range(count)]
    events = [asyncio.Event() for _ in observers]
    tasks = []
    for index, (observer, event) in enumerate(zip(observers, events, strict=True)):
        token = tokens[index // per_token]
        tasks.append(asyncio.create_task(observer.run(url, token, event)))
        await asyncio.sleep(0.005)  # consoles do not all open in the same millisecond
    await asyncio.gather(*(event.wait() for event in events))
    await asyncio.sleep(0.5)  # a socket closed right after opening counts as refused
    refused = sum(1 for o in observers if o.close_code is not None)
    print(f"ready {len(observers) - refused} {refused}", flush=True)
    started = time.monotonic()
    await asyncio.get_running_loop().run_in_executor(None, sys.stdin.read)
    elapsed = time.monotonic() - started
    for observer in observers:
        if observer.ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(observer.ws.close(), 2.0)
    for task in tasks:
        task.cancel()
    open_ones = [o for o in observers if o.close_code is None or o.close_code == 1000]
    closes: dict[str, int] = {}
    for observer in observers:
        if observer.close_code not in (None, 1000):
            key = f"{observer.close_code} {observer.close_reason}"
            closes[key] = closes.get(key, 0) + 1
    rates = [o.states / elapsed for o in open_ones] or [0.0]
    print(
        json.dumps(
            {
                "sockets": len(observers),
                "states_per_s_min": min(rates),
                "states_per_s_mean": sum(rates) / len(rates),
                "closes": closes,
            }
        ),
        flush=True,
    )


def main() -> None:
    """Entry point of ``python -m app.bench.observer_load``."""
    url, count, per_token = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    tokens = []
    for line in sys.stdin:
        if not line.strip():
            break
        tokens.append(line.strip())
    asyncio.run(_main(url, count, per_token, tokens))


if __name__ == "__main__":
    main()
