"""``episode``: std_msgs/String carrying one JSON object per finished episode.

``{"episode": int, "scenario": str, "seed": int, "outcome": "goal" | "timeout" | "reset",
"steps": int, "metrics": {...}}`` where ``metrics`` is ``sango_policy.metrics.summarise`` of
that one episode (the ``sango eval --json`` keys).
"""

from __future__ import annotations

import json
from typing import Any

from std_msgs.msg import String

from .errors import MessageError

OUTCOMES = ("goal", "timeout", "reset")
REQUIRED = ("episode", "outcome", "steps", "metrics")


def episode_to_msg(record: dict[str, Any]) -> String:
    if record.get("outcome") not in OUTCOMES:
        raise MessageError(f"episode: outcome must be one of {OUTCOMES}")
    return String(data=json.dumps(record, sort_keys=True))


def episode_from_msg(msg: String) -> dict[str, Any]:
    try:
        rec = json.loads(msg.data)
    except json.JSONDecodeError as exc:
        raise MessageError(f"episode: not JSON ({exc.msg})") from None
    if not isinstance(rec, dict) or any(k not in rec for k in REQUIRED):
        raise MessageError(f"episode: needs the keys {list(REQUIRED)}")
    if rec["outcome"] not in OUTCOMES:
        raise MessageError(f"episode: outcome must be one of {OUTCOMES}")
    return rec
