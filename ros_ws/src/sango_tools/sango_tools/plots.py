"""Training-progress figures from runs' ``episodes.csv`` (the paper's Figs.: discomfort,
group intrusion, reward per environment, averaged total reward)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from sango_policy.errors import PolicyError

COLUMNS = ("scenario", "timesteps", "discomfort", "group_intrusion_pct", "return", "success")
"""The episodes.csv columns the figures draw (``sango train`` writes them)."""


def _read(csv_path: Path) -> dict[str, np.ndarray]:
    try:
        with csv_path.open(newline="") as f:
            reader = csv.DictReader(f)
            # A run still training, or one killed, may end in a row cut short: rows with a
            # field missing are left out (every complete row has them all).
            rows = [r for r in reader if None not in r.values() and None not in r]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise PolicyError(f"{csv_path}: cannot read it as an episodes log ({exc})") from None
    if not rows:
        raise PolicyError(f"{csv_path}: no episodes logged yet")
    missing = [c for c in COLUMNS if c not in rows[0]]
    if missing:
        raise PolicyError(
            f"{csv_path}: not a training episodes log (no {', '.join(missing)} column; "
            "`sango train` writes one)"
        )
    cols: dict[str, np.ndarray] = {}
    for k in rows[0]:
        vals = [r[k] for r in rows]
        try:
            cols[k] = np.array([float(v) for v in vals])
        except ValueError:
            cols[k] = np.array(vals)
    if any(cols[c].dtype.kind != "f" for c in COLUMNS if c != "scenario"):
        raise PolicyError(f"{csv_path}: a drawn column holds values that are not numbers")
    return cols


def _smooth(y: np.ndarray, w: int = 50) -> np.ndarray:
    if len(y) < 2:
        return y
    w = max(1, min(w, len(y) // 5 or 1))
    c = np.cumsum(np.insert(y, 0, 0.0))
    out = (c[w:] - c[:-w]) / w
    return np.concatenate([np.full(w - 1, np.nan), out])


def make_plots(logs: Path, out: Path) -> list[Path]:
    """One PNG per metric; every run directory under ``logs`` with an episodes.csv is a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = sorted(p.parent for p in logs.rglob("episodes.csv"))
    if not runs:
        raise PolicyError(f"{logs}: no episodes.csv found under this directory")
    data = {r.name: _read(r / "episodes.csv") for r in runs}  # every log read before writing
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for key, title in (
        ("discomfort", "Discomfort progression"),
        ("group_intrusion_pct", "Group intrusion progression (% of steps)"),
        ("return", "Reward progression"),
        ("success", "Success rate"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
        for name, cols in data.items():
            scen = cols["scenario"]
            for s in sorted(set(scen.tolist())):
                m = scen == s
                ax.plot(cols["timesteps"][m], _smooth(cols[key][m]), label=f"{name} / {s}")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(key)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = out / f"{key}.png"
        fig.savefig(p)
        plt.close(fig)
        written.append(p)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for name, cols in data.items():
        ax.plot(cols["timesteps"], _smooth(cols["return"], 200), label=name)
    ax.set_title("Averaged total reward (all environments)")
    ax.set_xlabel("environment steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = out / "average_reward.png"
    fig.savefig(p)
    plt.close(fig)
    written.append(p)
    return written
