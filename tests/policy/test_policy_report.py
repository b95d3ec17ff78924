"""``sango report``: one row per eval JSON, labelled by agent."""

import json

import pytest

from sango_policy.errors import PolicyError
from sango_tools.report import results_table


def _write(path, policy, grouping, metrics):
    path.write_text(json.dumps({"scenario": "env-1", "policy": policy, "grouping": grouping,
                                "episodes": 3, "metrics": metrics}))  # fmt: skip
    return path


def test_rows_are_labelled_and_missing_metrics_show_na(tmp_path) -> None:
    m = {"success_pct": 50.0, "discomfort": 1.25}
    paths = [
        _write(tmp_path / "a.json", "mosang-eval-grouping.zip", True, m),
        _write(tmp_path / "b.json", "mine.zip", False, m),
        _write(tmp_path / "c.json", "greedy", True, m),
    ]
    rows = results_table(paths).splitlines()
    assert len(rows) == 5
    assert "| SANGO (PPO, grouping) | 3 | 50.00 |" in rows[2]
    assert "| PPO without grouping [mine.zip] |" in rows[3]
    assert "| greedy |" in rows[4] and "| 1.25 |" in rows[4] and "n/a" in rows[4]


def test_a_bad_file_is_named(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(PolicyError, match=r"bad\.json"):
        results_table([bad])
