"""docs/SOCIAL.md's tables from the committed eval JSON: Table I rows (the social agents, the
paper-reward agents, the planners), the discomfort cut grouping gives each pair, and the
issue's targets per scenario.

Usage: .venv/bin/python docs/results/social/table.py   (from the repository root)
"""

from __future__ import annotations

import json
from pathlib import Path

R = Path("docs/results")
SCENARIOS = ("env-1", "env-2", "env-3", "cog-complex")
ROWS = (  # label, file pattern ({s} = scenario)
    ("SANGO, social objective", "{s}-sango.json"),
    ("without grouping, social objective", "{s}-nogrouping.json"),
    ("SANGO, paper reward", "paper/{s}-sango.json"),
    ("without grouping, paper reward", "paper/{s}-nogrouping.json"),
    ("predictive planner, groups", "{s}-predictive.json"),
    ("predictive planner", "{s}-predictive-nogrouping.json"),
    ("greedy", "{s}-greedy.json"),
)
COLS = (
    ("success_pct", "success %"),
    ("dynamic_collision_pct", "contact % steps"),
    ("group_intrusion_pct", "group intrusion % steps"),
    ("discomfort", "discomfort"),
    ("wall_obstacle_collision_pct", "wall % steps"),
    ("timeout_pct", "timeout %"),
    ("path_length_steps", "steps"),
)
PAIRS = (
    ("social objective", "{s}-sango.json", "{s}-nogrouping.json"),
    ("paper reward", "paper/{s}-sango.json", "paper/{s}-nogrouping.json"),
    ("predictive planner", "{s}-predictive.json", "{s}-predictive-nogrouping.json"),
)


def metrics(path: Path) -> dict[str, float] | None:
    return json.loads(path.read_text())["metrics"] if path.is_file() else None


def table(scenarios: tuple[str, ...] = SCENARIOS, rows=ROWS, root: Path = R) -> str:
    out = ["| scenario | agent | episodes | " + " | ".join(c[1] for c in COLS) + " |"]
    out.append("|---|---|---|" + "---|" * len(COLS))
    for s in scenarios:
        for label, pat in rows:
            p = root / pat.format(s=s)
            if not p.is_file():
                continue
            d = json.loads(p.read_text())
            m = d["metrics"]
            cells = " | ".join(
                f"{m[k]:.1f}" if k != "discomfort" else f"{m[k]:.2f}" for k, _ in COLS
            )
            out.append(f"| {s} | {label} | {d['episodes']} | {cells} |")
    return "\n".join(out)


def cuts() -> str:
    out = ["| scenario | " + " | ".join(p[0] for p in PAIRS) + " |", "|---|" + "---|" * len(PAIRS)]
    for s in SCENARIOS:
        cells = []
        for _, g, ng in PAIRS:
            a, b = metrics(R / g.format(s=s)), metrics(R / ng.format(s=s))
            if a is None or b is None:
                cells.append("n/a")
                continue
            cut = 100.0 * (1.0 - a["discomfort"] / b["discomfort"])
            cells.append(f"{cut:.0f} % ({b['discomfort']:.2f} -> {a['discomfort']:.2f})")
        out.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def targets() -> str:
    out = [
        "| scenario | success >= 90 % | contact <= 1.0 % of steps | group intrusion <= 0.5 % | "
        "discomfort cut >= 60 % |",
        "|---|---|---|---|---|",
    ]
    for s in SCENARIOS:
        g, ng = metrics(R / f"{s}-sango.json"), metrics(R / f"{s}-nogrouping.json")
        if g is None or ng is None:
            continue
        cut = 100.0 * (1.0 - g["discomfort"] / ng["discomfort"])

        checks = (
            (g["success_pct"] >= 90, f"{g['success_pct']:.0f} %"),
            (g["dynamic_collision_pct"] <= 1.0, f"{g['dynamic_collision_pct']:.2f} %"),
            (g["group_intrusion_pct"] <= 0.5, f"{g['group_intrusion_pct']:.2f} %"),
            (cut >= 60, f"{cut:.0f} %"),
        )
        cells = " | ".join(f"{text} {'met' if ok else 'not met'}" for ok, text in checks)
        out.append(f"| {s} | {cells} |")
    return "\n".join(out)


def main() -> int:
    print("## Table I\n\n" + table() + "\n\n## Discomfort cut by grouping\n\n" + cuts())
    print("\n## Targets (the social SANGO agent)\n\n" + targets())
    unseen = R / "unseen"
    rows = (
        ("SANGO, social objective", "sango.json"),
        ("without grouping, social objective", "nogrouping.json"),
        ("SANGO, paper reward", "paper-sango.json"),
        ("without grouping, paper reward", "paper-nogrouping.json"),
        ("predictive planner, groups", "predictive.json"),
        ("predictive planner", "predictive-nogrouping.json"),
    )
    print("\n## Unseen blueprint\n\n" + table(("unseen",), rows, unseen))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
