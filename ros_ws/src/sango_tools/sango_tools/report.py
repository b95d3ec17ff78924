"""Markdown tables from ``sango eval --json`` files (docs/RESULTS.md is made with this)."""

from __future__ import annotations

import json
from pathlib import Path

from sango_policy.errors import PolicyError
from sango_policy.models import models_dir

COLUMNS = (
    ("success_pct", "success %"),
    ("dynamic_collision_pct", "dyn. coll. % steps"),
    ("wall_obstacle_collision_pct", "wall/obst. coll. % steps"),
    ("group_intrusion_pct", "group intr. % steps"),
    ("timeout_pct", "timeout %"),
    ("discomfort", "discomfort"),
    ("discomfort_people", "disc. people"),
    ("discomfort_groups", "disc. groups"),
    ("min_time_to_collision_s", "min TTC s"),
    ("stalled_time_s", "stalled s"),
    ("human_distance_m", "human dist. m"),
    ("path_length_steps", "path steps"),
    ("path_efficiency", "path eff."),
    ("personal_space_time_s", "personal s"),
    ("group_personal_space_time_s", "group personal s"),
    ("total_reward", "return"),
)


def _is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def results_table(paths: list[Path]) -> str:
    """One row per eval JSON: scenario, agent, episodes, then the metric columns."""
    if not paths:
        raise PolicyError("no eval JSON files given")
    head = "| scenario | agent | episodes | " + " | ".join(c[1] for c in COLUMNS) + " |"
    sep = "|" + "---|" * (3 + len(COLUMNS))
    rows = [head, sep]
    for p in paths:
        try:
            r = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise PolicyError(f"{p}: not an eval JSON ({exc})") from None
        missing = [
            k
            for k in ("policy", "grouping", "metrics", "scenario", "episodes")
            if not isinstance(r, dict) or k not in r
        ]
        if missing or not isinstance(r["metrics"], dict):
            what = "no " + ", ".join(missing) if missing else "metrics is not a mapping"
            raise PolicyError(f"{p}: not an eval JSON ({what}; `sango eval --json` writes one)")
        agent = str(r["policy"])
        if agent.endswith(".zip"):
            model = agent
            agent = "SANGO (PPO, grouping)" if r["grouping"] else "PPO without grouping"
            if not (models_dir() / model).is_file():  # not a shipped model: say which
                agent += f" [{model}]"
        m = r["metrics"]
        # Files written before a metric existed show n/a in its column.
        bad = [k for k, _ in COLUMNS if k in m and not _is_number(m[k])]
        if bad:
            raise PolicyError(f"{p}: not an eval JSON (metrics {', '.join(bad)}: not numbers)")
        vals = " | ".join(f"{m[k]:.2f}" if k in m else "n/a" for k, _ in COLUMNS)
        rows.append(f"| {r['scenario']} | {agent} | {r['episodes']} | {vals} |")
    return "\n".join(rows)
