"""The service's own settings (network, access, streaming); the stack's are ``stack.config.StackConfig``."""

from __future__ import annotations

import ipaddress
import os
import secrets
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator

TOKEN_ENV = "OFFROAD_NAV_TOKEN"
NICE_ENV = "OFFROAD_NAV_COMPUTE_NICE"


def default_compute_nice() -> int:
    """``$OFFROAD_NAV_COMPUTE_NICE`` when set (validated by the field), else 10."""
    return int(os.environ.get(NICE_ENV) or 10)


def default_token() -> str:
    """The bearer token from ``$OFFROAD_NAV_TOKEN``, else a fresh random one (printed at start)."""
    return os.environ.get(TOKEN_ENV) or secrets.token_urlsafe(18)


class ServiceSettings(BaseModel):
    """How the console is served."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field("127.0.0.1", description="interface the REST API and the page listen on")
    port: int = Field(8000, ge=0, le=65535, description="REST API / page port (0 = any free port)")
    viser_port: int = Field(8080, ge=0, le=65535, description="Viser 3D view port (0 = any free port)")
    viewer: bool = Field(True, description="start the Viser 3D scene")
    token: str = Field(default_factory=default_token, min_length=8, description="bearer token for commands")
    protect_reads: bool | None = Field(
        None,
        description="also require the token on read-only endpoints and the stream (None: on whenever the "
        "service listens beyond loopback, off on loopback; resolved to a bool at construction)",
    )
    cors_origins: list[str] | None = Field(None, description="allowed origins (default: the console's own)")
    ws_hz: float = Field(10.0, gt=0.0, le=30.0, description="default costmap stream rate (frames per second)")
    front_process: bool = Field(
        True,
        description="answer GET /status and the costmap stream from a separate process (its own GIL); "
        "every other request is forwarded to the stack process",
    )
    snapshot_hz: float = Field(
        20.0, gt=0.0, le=50.0, description="how often the stack ships status / stream snapshots to the front"
    )
    compute_nice: int = Field(
        default_factory=default_compute_nice,
        ge=0,
        le=19,
        validate_default=True,
        description="OS niceness of the stack's compute threads (the API's threads and the front process "
        "keep theirs), so the API answers while the stack is CPU-bound; 0 = leave priorities alone "
        "(default: $OFFROAD_NAV_COMPUTE_NICE, else 10)",
    )
    worlds_dirs: list[Path] = Field(
        default_factory=list,
        description="folders whose world files POST /sim/reset may load, besides the built-in worlds "
        "(serve --worlds-dir); no other path on the server is opened",
    )
    state_file: Path | None = Field(
        None,
        description="where live params and mode are saved on every change and restored from at start "
        "(serve: --state-file / $OFFROAD_NAV_STATE, else $XDG_STATE_HOME/offroad-nav/state.json); "
        "None = nothing saved",
    )
    restore_state: bool = Field(True, description="restore the state file at start (serve --fresh: no)")
    presets_dir: Path | None = Field(
        None,
        description="folder of user presets (POST /params/preset/save writes there; POST /params/preset "
        "and serve --preset read it); None = built-in presets only",
    )
    ws_send_timeout_s: float = Field(
        1.0, gt=0.0, le=10.0, description="a send slower than this drops the client"
    )
    max_body_bytes: int = Field(
        1 << 20,
        ge=1024,
        le=1 << 30,
        description="largest request body accepted (413 beyond, while streaming)",
    )
    max_streams_per_client: int = Field(
        4, ge=1, le=64, description="costmap stream subscribers one client address may hold at once"
    )
    tls_cert: Path | None = Field(None, description="PEM certificate: serve the public port over HTTPS")
    tls_key: Path | None = Field(None, description="PEM private key of ``tls_cert``")

    @model_validator(mode="after")
    def _resolve(self) -> ServiceSettings:
        if self.protect_reads is None:
            self.protect_reads = not self.loopback
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("tls_cert and tls_key go together")
        for path in (self.tls_cert, self.tls_key):
            if path is not None and not path.is_file():
                raise ValueError(f"no such file: {path}")
        return self

    @property
    def loopback(self) -> bool:
        """True when the public port listens on a loopback interface only."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False

    @property
    def tls(self) -> bool:
        return self.tls_cert is not None

    def transport_warning(self) -> str | None:
        """Why the transport is unsafe: plain HTTP beyond loopback (the token would cross the network)."""
        if self.loopback or self.tls:
            return None
        return (
            f"listening on {self.host} over plain HTTP: the token crosses the network in clear "
            "(serve --tls-cert FILE --tls-key FILE)"
        )

    def origins(self, port: int | None = None) -> list[str]:
        """CORS origins: the configured ones, else the page's own origin (with localhost for loopback)."""
        if self.cors_origins is not None:
            return list(self.cors_origins)
        p = port or self.port
        hosts = {self.host}
        if self.host in ("127.0.0.1", "localhost", "0.0.0.0"):
            hosts |= {"127.0.0.1", "localhost"}
        return sorted(f"http://{h}:{p}" for h in hosts if h != "0.0.0.0")
