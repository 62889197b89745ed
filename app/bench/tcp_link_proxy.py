"""A poor Internet link for TCP on loopback, for the benches and the tests: a byte proxy on
127.0.0.1 that forwards every connection to a target and delays what it carries, each way,
by a delay with a uniform jitter, in order (TCP never delivers a segment before the one
before it). Every so often it holds both directions for a while, then delivers all that was
held back at once and in order, as TCP does when it retransmits a lost segment: the stalls
that a websocket's messages see on a lossy link. It does not parse what it carries, so an
HTTP upgrade to a websocket passes through untouched. The proxy runs its own event loop in
a thread of its own, so that synchronous code, or code on another loop, can use it."""

from __future__ import annotations

import asyncio
import itertools
import random
import time

from app.bench.emulator_thread import EmulatorThread

CHUNK_BYTES = 65536  # most bytes read from a socket at once
QUEUED_CHUNKS = 1024  # chunks waiting for their delivery, per direction, before reading stops


class TcpLinkProxy(EmulatorThread):
    """Forwards the connections accepted on ``127.0.0.1:{port}`` to ``target`` over an
    emulated link, from :meth:`start` until :meth:`stop` (or as a context manager).

    Each chunk read from one side is delivered to the other ``delay_ms`` ± a uniform random
    ``jitter_ms`` after it came, or right after the chunk before it if that is later. Every
    ``hold_every_s`` seconds after the start (none if ``None``), nothing is delivered in
    either direction for ``hold_ms``; then everything held is delivered in order. Closing
    one side of a connection closes the other, once what it sent before has been delivered.
    """

    thread_name = "tcp-link-proxy"
    what = "the proxy"

    def __init__(
        self,
        target: tuple[str, int],
        *,
        delay_ms: float = 0.0,
        jitter_ms: float = 0.0,
        hold_every_s: float | None = None,
        hold_ms: float = 0.0,
        seed: int = 0,
    ) -> None:
        if delay_ms < 0 or jitter_ms < 0 or hold_ms < 0:
            raise ValueError("delay_ms, jitter_ms and hold_ms must not be negative")
        if hold_every_s is not None and not 0 < hold_ms / 1000 < hold_every_s:
            raise ValueError("a hold must last more than 0 and less than hold_every_s")
        super().__init__()
        self.target = target
        self.delay_ms = delay_ms
        self.jitter_ms = jitter_ms
        self.hold_every_s = hold_every_s
        self.hold_ms = hold_ms
        self.holds = 0  # holds begun since the start
        self.held_since: float | None = None  # [s] time.monotonic() the current hold began (None: none)
        self.connections = 0  # connections accepted since the start
        self.bytes_to_target = 0  # bytes delivered from the clients to the target
        self.bytes_to_client = 0  # bytes delivered from the target to the clients
        self._random = random.Random(seed)
        self._delivering: asyncio.Event | None = None  # cleared during a hold
        self._connection_tasks: set[asyncio.Task[None]] = set()

    def _run(self) -> None:
        asyncio.run(self._serve_until_stopped())

    async def _serve_until_stopped(self) -> None:
        stopping = self._begin()
        self._delivering = asyncio.Event()
        self._delivering.set()
        try:
            server = await asyncio.start_server(self._connect, "127.0.0.1", 0)
        except OSError as error:
            self._listen_failed(error)
            return
        holding = asyncio.create_task(self._hold_periodically()) if self.hold_every_s else None
        self._listening_on(server.sockets[0].getsockname()[1])
        await stopping.wait()
        server.close()
        if holding is not None:
            holding.cancel()
        for task in list(self._connection_tasks):
            task.cancel()
        await asyncio.gather(*self._connection_tasks, return_exceptions=True)
        await server.wait_closed()

    async def _hold_periodically(self) -> None:
        assert self._delivering is not None and self.hold_every_s is not None
        loop = asyncio.get_running_loop()
        start_s = loop.time()
        for number in itertools.count(1):
            hold_start_s = start_s + number * self.hold_every_s
            await asyncio.sleep(hold_start_s - loop.time())
            self._delivering.clear()
            self.holds += 1
            self.held_since = time.monotonic()
            await asyncio.sleep(hold_start_s + self.hold_ms / 1000 - loop.time())
            self.held_since = None
            self._delivering.set()

    async def _connect(
        self, client_reader: asyncio.StreamReader, client_writer: asyncio.StreamWriter
    ) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._connection_tasks.add(task)
        self.connections += 1
        try:
            try:
                target_reader, target_writer = await asyncio.open_connection(*self.target)
            except OSError:
                client_writer.close()
                return
            await self._carry(client_reader, client_writer, target_reader, target_writer)
        except asyncio.CancelledError:  # by stop(): an end, not a failure, for asyncio's streams
            return
        finally:
            self._connection_tasks.discard(task)

    async def _carry(
        self,
        client_reader: asyncio.StreamReader,
        client_writer: asyncio.StreamWriter,
        target_reader: asyncio.StreamReader,
        target_writer: asyncio.StreamWriter,
    ) -> None:
        directions = [
            asyncio.create_task(self._carry_one_way(client_reader, target_writer, to_target=True)),
            asyncio.create_task(self._carry_one_way(target_reader, client_writer, to_target=False)),
        ]
        try:
            await asyncio.wait(directions, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for writer in (client_writer, target_writer):
                writer.close()
            for direction in directions:
                direction.cancel()
            await asyncio.gather(*directions, return_exceptions=True)

    async def _carry_one_way(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, *, to_target: bool
    ) -> None:
        """Deliver what ``reader`` gives to ``writer``, in order, each chunk at its due time;
        returns once the end of the stream has been delivered, or writing failed."""
        assert self._delivering is not None
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue(QUEUED_CHUNKS)
        reading = asyncio.create_task(self._read_chunks(reader, queue))
        try:
            while True:
                due_s, data = await queue.get()
                await asyncio.sleep(due_s - loop.time())
                await self._delivering.wait()
                if not data or writer.is_closing():
                    return
                writer.write(data)
                if to_target:
                    self.bytes_to_target += len(data)
                else:
                    self.bytes_to_client += len(data)
                try:
                    await writer.drain()
                except OSError:
                    return
        finally:
            reading.cancel()

    async def _read_chunks(
        self, reader: asyncio.StreamReader, queue: asyncio.Queue[tuple[float, bytes]]
    ) -> None:
        """Queue each chunk read with its due time [s, loop time], then b"" for the end."""
        loop = asyncio.get_running_loop()
        last_due_s = 0.0  # when the chunk before is due
        while True:
            try:
                data = await reader.read(CHUNK_BYTES)
            except OSError:
                data = b""
            last_due_s = max(loop.time() + self._one_way_delay_s(), last_due_s)
            await queue.put((last_due_s, data))
            if not data:
                return

    def _one_way_delay_s(self) -> float:
        """A chunk's delay [s]: the delay ± a uniform jitter, never negative."""
        return max(0.0, self.delay_ms + self._random.uniform(-self.jitter_ms, self.jitter_ms)) / 1000
