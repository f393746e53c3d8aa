"""How this stack joins a DDS network: :class:`DdsConfig` and the Cyclone DDS XML configuration it writes.

ROS 2 nodes of one robot share a domain id (``ROS_DOMAIN_ID``). Which network interface Cyclone uses, whether
it may multicast for discovery and which hosts it contacts directly are the choices a robot's network needs:
a robot on its own WiFi usually multicasts; a robot on a shared network should turn multicast off and list
its peers. Every packet goes to a discovery peer, a multicast group (only with ``multicast``), or an address
a discovered participant announced.
"""

from __future__ import annotations

import os
import re
from xml.sax.saxutils import escape, quoteattr

from pydantic import BaseModel, ConfigDict, Field, field_validator

#: ROS 2's environment variable for the domain id.
DOMAIN_ENV = "ROS_DOMAIN_ID"
#: The largest domain id whose ports fit the UDP port range (RTPS port mapping, ROS 2's documented limit).
MAX_DOMAIN_ID = 232


def _domain_from_env() -> int:
    raw = os.environ.get(DOMAIN_ENV, "").strip()
    if not raw:
        return 0
    if not raw.isdigit() or int(raw) > MAX_DOMAIN_ID:
        raise ValueError(f"{DOMAIN_ENV}={raw!r}: a domain id is an integer 0..{MAX_DOMAIN_ID}")
    return int(raw)


class DdsConfig(BaseModel):
    """A DDS participant's network settings (the robot file's ``dds:`` section)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    domain_id: int = Field(
        default_factory=_domain_from_env,
        ge=0,
        le=MAX_DOMAIN_ID,
        description=f"DDS domain id; default ${DOMAIN_ENV}, else 0",
    )
    interface: str | None = Field(
        None,
        min_length=1,
        description="network interface name or address to use (e.g. wlan0, lo, 192.168.1.10); None: Cyclone "
        "picks the best one",
    )
    peers: tuple[str, ...] = Field(
        (), description="unicast discovery peers (addresses or host names), e.g. the robot's computer"
    )
    multicast: bool = Field(
        True, description="use multicast (discovery and data); off: unicast to the peers only"
    )
    socket_receive_buffer_bytes: int = Field(
        4 * 1024 * 1024,
        ge=64 * 1024,
        le=256 * 1024 * 1024,
        description="UDP receive buffer requested (B): a large cloud arrives as a burst of fragments; the "
        "kernel caps it at net.core.rmem_max",
    )
    max_participants: int = Field(
        32,
        ge=1,
        le=120,
        description="participants per host reachable without multicast (unicast discovery probes this many "
        "port pairs on each peer)",
    )
    use_sim_time: bool = Field(False, description="stamp and judge time by /clock instead of the wall clock")
    trace_file: str | None = Field(
        None,
        min_length=1,
        description="write Cyclone's trace (interfaces, sockets, discovery, addresses) to this file; for "
        "debugging discovery",
    )

    @field_validator("peers")
    @classmethod
    def _peer_names(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        for p in v:
            if not re.fullmatch(r"[A-Za-z0-9.:\-\[\]_]+", p):
                raise ValueError(f"peer {p!r}: an address or host name, optionally with :port")
        return v


def loopback_config(domain_id: int = 0, **overrides: object) -> DdsConfig:
    """The configuration tests use: interface ``lo``, no multicast, the only peer 127.0.0.1, so nothing is
    sent to any other address."""
    return DdsConfig(domain_id=domain_id, interface="lo", multicast=False, peers=("127.0.0.1",), **overrides)


def interface_is_address(interface: str) -> bool:
    """Whether ``interface`` is an IPv4 / IPv6 address (else an interface name such as ``wlan0``)."""
    return re.fullmatch(r"[0-9.]+|[0-9a-fA-F]*:[0-9a-fA-F:.]*", interface) is not None


def cyclone_xml(config: DdsConfig) -> str:
    """The Cyclone DDS XML configuration (``CYCLONEDDS_URI`` content) for ``config``."""
    general = []
    if config.interface is not None:
        iface = config.interface
        key = "address" if interface_is_address(iface) else "name"
        general.append(
            f"<Interfaces><NetworkInterface {key}={quoteattr(iface)} "
            f'multicast="{"true" if config.multicast else "false"}"/></Interfaces>'
        )
    general.append(f"<AllowMulticast>{'default' if config.multicast else 'false'}</AllowMulticast>")
    discovery = [
        "<ParticipantIndex>auto</ParticipantIndex>",
        f"<MaxAutoParticipantIndex>{config.max_participants - 1}</MaxAutoParticipantIndex>",
    ]
    if config.peers:
        peers = "".join(f"<Peer address={quoteattr(p)}/>" for p in config.peers)
        discovery.append(f"<Peers>{peers}</Peers>")
    buf = config.socket_receive_buffer_bytes
    tracing = ""
    if config.trace_file is not None:
        out = escape(config.trace_file)
        tracing = f"<Tracing><Verbosity>fine</Verbosity><OutputFile>{out}</OutputFile></Tracing>"
    return (
        '<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">'
        f"<General>{''.join(general)}</General>"
        f"<Discovery>{''.join(discovery)}</Discovery>"
        # min "default": a kernel cap (net.core.rmem_max) below max is logged by Cyclone, not fatal
        f'<Internal><SocketReceiveBufferSize min="default" max={quoteattr(f"{buf}B")}/></Internal>'
        f"{tracing}</Domain></CycloneDDS>"
    )
