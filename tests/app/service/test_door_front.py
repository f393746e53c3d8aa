"""The front process as the one public door: the token never on its command line, the raw path
forwarded, a 200 MB body without the token refused unread, backend connections not reused after an
error (with idempotent requests retried), TLS, and the 3D view proxied at /viewer/."""

from __future__ import annotations

import asyncio
import http.client
import json
import os
import shutil
import socket
import ssl
import subprocess
from pathlib import Path

import httpx
import pytest

from app.service import Service, ServiceSettings
from app.service.front import FrontApp, Snapshots
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages

TOKEN = "front-door-token-123456"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _service(**kw) -> Service:
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    return Service(nav, ServiceSettings(**{"port": 0, "viewer": False, "token": TOKEN, **kw}))


@pytest.fixture(scope="module")
def front():
    svc = _service()
    svc.start()
    yield svc
    svc.stop()


def _rss(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


def test_the_token_is_not_on_the_front_process_command_line(front):
    cmdline = Path(f"/proc/{front._front.pid}/cmdline").read_bytes()
    assert b"app.service.front" in cmdline and TOKEN.encode() not in cmdline
    environ = Path(f"/proc/{front._front.pid}/environ").read_bytes()
    assert TOKEN.encode() not in environ


def _raw_get(url: str, path: str) -> int:
    host, port = url.removeprefix("http://").split(":")
    conn = http.client.HTTPConnection(host, int(port), timeout=10)
    try:
        conn.request("GET", path)  # sent byte for byte: no client-side normalisation
        return conn.getresponse().status
    finally:
        conn.close()


def test_the_raw_path_is_forwarded(front):
    assert _raw_get(front.url, "/missions/%1B") == 404
    assert _raw_get(front.url, "/missions/%2e%2e%2fstatus") == 404  # never resolves to /status
    assert _raw_get(front.url, "/params/%2e%2e%2fstatus") in (404, 405)
    assert _raw_get(front.url, "/status") == 200


def test_a_200_mb_body_without_the_token_is_refused_unread(front):
    host, port = "127.0.0.1", front.port
    pids = {"front": front._front.pid, "stack": os.getpid()}
    before = {k: _rss(p) for k, p in pids.items()}
    chunk = b" " * (1 << 20)
    sock = socket.create_connection((host, port), timeout=10)
    try:
        head = f"POST /goals HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
        sock.sendall((head + "Content-Length: 200000000\r\n\r\n").encode())
        sent = 0
        with pytest.raises(OSError):  # the server answers and closes long before 200 MB went out
            sock.settimeout(2.0)
            while sent < 200_000_000:
                sent += sock.send(chunk)
            raise OSError("all 200 MB were accepted")
    except OSError:
        pass
    finally:
        sock.close()
    after = {k: _rss(p) for k, p in pids.items()}
    assert sent < 100_000_000
    for k in pids:
        assert after[k] - before[k] < 50 * (1 << 20), f"{k} grew by {(after[k] - before[k]) >> 20} MiB"
    # the same request, read back: 401 straight from the headers
    sock = socket.create_connection((host, port), timeout=10)
    try:
        sock.sendall((head + "Content-Length: 200000000\r\n\r\n").encode())
        assert sock.recv(4096).split(b"\r\n", 1)[0].endswith(b"401 Unauthorized")
    finally:
        sock.close()
    r = httpx.post(
        f"{front.url}/goals", content=b" " * (2 << 20), headers={**AUTH, "Content-Type": "application/json"}
    )
    assert r.status_code == 413


class PoisoningBackend:
    """A keep-alive HTTP backend whose connections die with an error: after ``/boom`` (a 500) every
    connection open at that moment reads its next request and closes without an answer, the way a
    pooled connection to a backend that failed does. New connections work."""

    def __init__(self) -> None:
        self.generation = 0
        self.served: list[tuple[str, str]] = []
        self.port = 0

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        born = self.generation
        try:
            while True:
                head = await reader.readuntil(b"\r\n\r\n")
                lines = head.decode("latin-1").split("\r\n")
                method, path, _ = lines[0].split(" ")
                length = next(
                    (
                        int(v)
                        for k, _, v in (ln.partition(": ") for ln in lines[1:])
                        if k.lower() == "content-length"
                    ),
                    0,
                )
                await reader.readexactly(length)
                if born < self.generation:
                    break  # dead connection: no answer
                if path == "/boom":
                    self.generation += 1
                    status, body = "500 Internal Server Error", b'{"detail":"boom"}'
                else:
                    self.served.append((method, path))
                    status, body = "200 OK", json.dumps({"method": method, "path": path}).encode()
                head = f"HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {len(body)}"
                writer.write(f"{head}\r\n\r\n".encode() + body)
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            writer.close()


async def _drive_front(requests: list[tuple[str, str]], poison_first: bool) -> list[int]:
    backend = PoisoningBackend()
    server = await asyncio.start_server(backend._handle, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]

    class Pipe:
        def send(self, _msg) -> None:
            pass

    settings = ServiceSettings(port=0, viewer=False, token=TOKEN)
    app = FrontApp(Snapshots(), Pipe(), f"http://127.0.0.1:{port}", settings)
    statuses = []
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://front") as c:
        for _ in range(4):  # a pool of warm connections
            await asyncio.gather(*(c.get("/warm") for _ in range(4)))
        if poison_first:
            statuses.append((await c.get("/boom")).status_code)
        for method, path in requests:
            statuses.append(
                (await c.request(method, path, headers=AUTH, json={"x": 1.0, "y": 2.0})).status_code
            )
    server.close()
    await server.wait_closed()
    return statuses


def test_after_a_backend_500_the_next_requests_and_the_cancel_all_succeed():
    requests = [("GET", "/status"), ("POST", "/goals"), ("GET", "/goals/current")] * 6 + [
        ("DELETE", "/goals/current"),
        ("GET", "/status"),
    ]
    statuses = asyncio.run(asyncio.wait_for(_drive_front(requests, poison_first=True), 30))
    assert statuses[0] == 500 and len(statuses) == 21
    assert statuses[1:] == [200] * 20


def _openssl_cert(tmp: Path) -> tuple[Path, Path]:
    cert, key = tmp / "cert.pem", tmp / "key.pem"
    try:
        from cryptography import x509  # noqa: F401
    except ImportError:
        if shutil.which("openssl") is None:
            pytest.skip("neither the cryptography package nor the openssl CLI to make a test certificate")
        subprocess.run(
            [
                "openssl",
                "req",
                "-x509",
                "-newkey",
                "ec",
                "-pkeyopt",
                "ec_paramgen_curve:prime256v1",
                "-nodes",
                "-keyout",
                str(key),
                "-out",
                str(cert),
                "-days",
                "1",
                "-subj",
                "/CN=127.0.0.1",
                "-addext",
                "subjectAltName=IP:127.0.0.1",
            ],
            check=True,
            capture_output=True,
            timeout=30,
        )
        return cert, key
    return _cryptography_cert(cert, key)


def _cryptography_cert(cert: Path, key: Path) -> tuple[Path, Path]:
    import datetime
    import ipaddress

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    k = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "127.0.0.1")])
    now = datetime.datetime.now(datetime.UTC)
    c = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(k.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now)
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(
            x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), False
        )
        .sign(k, hashes.SHA256())
    )
    key.write_bytes(
        k.private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
        )
    )
    cert.write_bytes(c.public_bytes(serialization.Encoding.PEM))
    return cert, key


@pytest.mark.parametrize("front_process", [True, False], ids=["front", "in-process"])
def test_tls_on_the_public_door(tmp_path, front_process):
    cert, key = _openssl_cert(tmp_path)
    svc = _service(tls_cert=cert, tls_key=key, front_process=front_process)
    svc.start()
    try:
        assert svc.url.startswith("https://")
        ctx = ssl.create_default_context(cafile=str(cert))
        r = httpx.get(f"{svc.url}/status", verify=ctx)
        assert r.status_code == 200 and r.json()["service"] == {
            "tls": True,
            "loopback": True,
            "protect_reads": False,
            "warning": None,
        }
        with pytest.raises(httpx.HTTPError):  # plain HTTP on the TLS port gets nowhere
            httpx.get(svc.url.replace("https://", "http://") + "/status", timeout=5)
    finally:
        svc.stop()


def test_the_3d_view_is_reached_only_through_the_door():
    from app.api.door import SESSION_COOKIE, session_value
    from tests.app.viewer import viser_client

    svc = _service(viewer=True, viser_port=0)
    svc.start()
    try:
        nav, viewer = svc.nav, svc.app.state.viewer
        assert viewer.host == "127.0.0.1"  # never a public listener
        page = httpx.get(f"{svc.url}/viewer/")
        assert page.status_code == 200 and "<html" in page.text.lower()
        ws = svc.url.replace("http://", "ws://") + "/viewer/"
        rig = viewer.panel.handles["ground.csf.rigidness"]
        msg = [viser_client.gui_update(rig, 2.0)]
        viser_client.send(ws, msg)  # through the door, no session: read-only
        assert nav.param("ground.csf.rigidness") == 6
        cookie = {"Cookie": f"{SESSION_COOKIE}={session_value(TOKEN)}"}
        with pytest.raises(Exception, match="403"):  # another origin: refused at the upgrade
            viser_client.send(ws, msg, headers=cookie, origin="http://evil.example")
        viser_client.send(ws, msg, headers=cookie, origin=svc.url)  # the console's session: commands
        assert nav.param("ground.csf.rigidness") == 2
    finally:
        svc.stop()
