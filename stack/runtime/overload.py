"""Which stages cannot keep their rates: the ``behind`` / ``overload`` part of ``/status`` ``health``."""

from __future__ import annotations

from typing import Any


def overload(stages: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """From :meth:`ThreadedRunner.stats` entries: ``behind`` (names of the stages whose achieved step rate
    is below ``1 / safety.slow_factor`` of the expected one, see ``stack.runtime.watchdog``) and
    ``overload``, for every stage that is behind, slow or stalled: its ``achieved_hz`` (steps per second),
    ``expected_hz`` (its rate, or its trigger's publish rate when lower), configured ``rate_hz`` and
    ``timing``. Both empty where the runner measures no rates (the stepped runner)."""
    behind = sorted(n for n, s in stages.items() if s.get("behind"))
    late = {n for n, s in stages.items() if s.get("timing", "ok") != "ok"} | set(behind)
    return {
        "behind": behind,
        "overload": {
            n: {
                "achieved_hz": stages[n].get("achieved_hz"),
                "expected_hz": stages[n].get("expected_hz"),
                "rate_hz": stages[n].get("rate_hz"),
                "timing": stages[n].get("timing", "ok"),
            }
            for n in sorted(late)
        },
    }
