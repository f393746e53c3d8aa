"""One Cyclone DDS domain per domain id and process: Cyclone takes a domain's configuration once, so the
nodes of one process share it and must agree on it."""

from __future__ import annotations

import threading

from cyclonedds.core import DDSException
from cyclonedds.domain import Domain


class Domains:
    """One Cyclone domain per domain id and process, shared by the nodes configured identically."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._open: dict[int, tuple[str, Domain, int]] = {}

    def acquire(self, domain_id: int, xml: str) -> None:
        with self._lock:
            if domain_id in self._open:
                have, dom, n = self._open[domain_id]
                if have != xml:
                    raise ValueError(
                        f"DDS domain {domain_id} is already open in this process with another configuration"
                    )
                self._open[domain_id] = (have, dom, n + 1)
            else:
                try:
                    dom = Domain(domain_id, xml)
                except DDSException as e:
                    raise RuntimeError(
                        f"DDS domain {domain_id}: Cyclone DDS did not start with this configuration ({e}; "
                        "its reason is on stderr)"
                    ) from None
                self._open[domain_id] = (xml, dom, 1)

    def release(self, domain_id: int) -> None:
        with self._lock:
            xml, dom, n = self._open[domain_id]
            if n > 1:
                self._open[domain_id] = (xml, dom, n - 1)
            else:
                del self._open[domain_id]
                delete_entity(dom)


#: the process's open domains
DOMAINS = Domains()


def delete_entity(entity: object) -> None:
    """Delete a Cyclone entity now (and its children); idempotent, as its finaliser is."""
    entity.__del__()
