"""The console load check's own parts: the raw keep-alive client and the CPU shares."""

from __future__ import annotations

import asyncio
import os

import pytest

from app.perf.api import CpuShare, RawClient


async def _serve(responses: list[bytes]) -> tuple[asyncio.Server, int, list[bytes]]:
    """A loopback server answering each request on a connection with the next of ``responses``."""
    seen: list[bytes] = []

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        for body in responses:
            try:
                seen.append(await reader.readuntil(b"\r\n\r\n"))
            except asyncio.IncompleteReadError:
                break
            writer.write(body)
            await writer.drain()
        writer.close()

    server = await asyncio.start_server(handle, "127.0.0.1", 0)
    return server, server.sockets[0].getsockname()[1], seen


def test_raw_client_keeps_the_connection_and_reads_exact_bodies():
    async def main() -> None:
        ok = b'HTTP/1.1 200 OK\r\ncontent-length: 7\r\ncontent-type: application/json\r\n\r\n{"a":1}'
        teapot = b"HTTP/1.1 418 I'm a teapot\r\nContent-Length: 2\r\n\r\nno"
        server, port, seen = await _serve([ok, teapot])
        client = RawClient("127.0.0.1", port)
        assert await client.get("/status") == (200, b'{"a":1}')
        assert await client.get("/x?y=1") == (418, b"no")  # same connection: the server answers in turn
        assert seen[0].startswith(b"GET /status HTTP/1.1\r\n") and seen[1].startswith(b"GET /x?y=1 ")
        await client.close()
        server.close()

    asyncio.run(main())


def test_raw_client_refuses_a_body_without_length_and_reconnects():
    async def main() -> None:
        chunked = b"HTTP/1.1 200 OK\r\ntransfer-encoding: chunked\r\n\r\n2\r\nab\r\n0\r\n\r\n"
        ok = b"HTTP/1.1 200 OK\r\ncontent-length: 2\r\n\r\nok"
        server, port, _ = await _serve([chunked])
        client = RawClient("127.0.0.1", port)
        with pytest.raises(ValueError):
            await client.get("/status")
        server.close()
        server2, port2, _ = await _serve([ok])
        client.port = port2
        assert await client.get("/status") == (200, b"ok")  # the broken connection was dropped
        await client.close()
        server2.close()

    asyncio.run(main())


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads /proc")
def test_cpu_share_counts_this_process_busy_time():
    share = CpuShare({"me": [os.getpid()], "nobody": []})
    share.start()
    x = 0
    for k in range(3_000_000):
        x += k * k
    got = share.stop()
    assert got["me"] > 1.0 and got["nobody"] == 0.0
