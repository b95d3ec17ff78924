"""The package graph points one way, and every package declares exactly what it imports.

Layers, bottom first (README, "Layout"): the core libraries sango_sim <- sango_grouping <-
sango_policy; the message adapters sango_msgs_py; the three node packages; the tools on top
(bringup holds no Python package). A module may import only packages below its own; the
check walks every import statement of every module (function-local ones included), so a
cycle hidden in a function or left out of package.xml fails here.
"""

from __future__ import annotations

import ast
import configparser
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros_ws" / "src"

# import package -> (package folder with the metadata, the import packages it may use)
CORE = {"sango_sim", "sango_grouping", "sango_policy"}
PACKAGES: dict[str, tuple[Path, set[str]]] = {
    "sango_sim": (ROOT / "sango_sim", set()),
    "sango_grouping": (ROOT / "sango_grouping", {"sango_sim"}),
    "sango_policy": (ROOT / "sango_policy", {"sango_sim", "sango_grouping"}),
    "sango_msgs_py": (ROOT / "sango_msgs_py", CORE),
    "sango_sim_ros": (SRC / "sango_sim", CORE | {"sango_msgs_py"}),
    "sango_grouping_ros": (SRC / "sango_grouping", CORE | {"sango_msgs_py"}),
    "sango_policy_ros": (SRC / "sango_policy", CORE | {"sango_msgs_py"}),
    "sango_tools": (SRC / "sango_tools", CORE | {"sango_msgs_py"}),
}
FIRST_PARTY = set(PACKAGES)
# Import name -> distribution name, for the imports that differ.
DIST = {
    "sango_sim": "sango-sim-core",
    "sango_grouping": "sango-grouping-core",
    "sango_policy": "sango-policy-core",
    "sklearn": "scikit-learn",
    "PIL": "pillow",
    "yaml": "pyyaml",
    "stable_baselines3": "stable-baselines3",
}
# Declared for what they do at run time, not imported by name.
RUNTIME_ONLY = {
    "setuptools",  # ament_python's console scripts
    "imageio-ffmpeg",  # imageio's MP4 writer plugin
    "tensorboard",  # SB3's TensorBoard logger
    "rich",  # SB3's progress bar
    "tqdm",  # SB3's progress bar
}

RUNTIME_ONLY_ROS = {
    "sango_bringup",  # sango_tools reads its graph.yaml and params (data, not code)
}


def _is_ros(name: str) -> bool:
    return name in ("rclpy", "rcl_interfaces", "builtin_interfaces") or name.endswith(
        ("_msgs", "_srvs")
    )


def imports_of(pkg: str) -> dict[str, set[Path]]:
    """Top-level names imported anywhere in the package -> the files importing them."""
    folder = PACKAGES[pkg][0] / pkg
    out: dict[str, set[Path]] = {}
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                top = n.split(".")[0]
                if top != pkg and top not in sys.stdlib_module_names:
                    out.setdefault(top, set()).add(path.relative_to(ROOT))
    return out


def declared_pip(pkg: str) -> set[str]:
    folder = PACKAGES[pkg][0]
    if (folder / "pyproject.toml").is_file():
        reqs = tomllib.loads((folder / "pyproject.toml").read_text())["project"]["dependencies"]
    else:
        cfg = configparser.ConfigParser()
        cfg.read(folder / "setup.cfg")
        reqs = [r for r in cfg["options"]["install_requires"].split("\n") if r.strip()]
    out = set()
    for r in reqs:
        name = r.split(";")[0].strip()
        for sep in "=<>[ ~!":
            name = name.split(sep)[0]
        out.add(name.lower())
    return out


def declared_ros(pkg: str) -> set[str]:
    xml = PACKAGES[pkg][0] / "package.xml"
    if not xml.is_file():
        return set()
    root = ET.parse(xml).getroot()
    return {e.text or "" for e in root if e.tag in ("depend", "exec_depend")}


@pytest.mark.parametrize("pkg", sorted(PACKAGES))
def test_imports_point_down_the_graph(pkg: str) -> None:
    allowed = PACKAGES[pkg][1]
    wrong = {
        name: sorted(str(f) for f in files)
        for name, files in imports_of(pkg).items()
        if name in FIRST_PARTY and name not in allowed
    }
    assert not wrong, f"{pkg} imports packages above it or beside it: {wrong}"


@pytest.mark.parametrize("pkg", sorted(PACKAGES))
def test_metadata_declares_exactly_what_is_imported(pkg: str) -> None:
    imported = imports_of(pkg)
    pip = declared_pip(pkg)
    ros = declared_ros(pkg)
    # sango_msgs_py is both a ROS package (package.xml) and a pip one (the venv install).
    ros_imports = {n for n in imported if _is_ros(n) or n == "sango_msgs_py"}
    pip_imports = {DIST.get(n, n).lower() for n in imported if not _is_ros(n)}
    if pkg in CORE:
        assert not ros_imports, f"core package {pkg} imports ROS: {sorted(ros_imports)}"
        assert not (PACKAGES[pkg][0] / "package.xml").exists(), (
            "core libraries are not ROS packages"
        )
    missing_ros = ros_imports - ros
    assert not missing_ros, f"{pkg}/package.xml does not declare {sorted(missing_ros)}"
    missing_pip = pip_imports - pip
    assert not missing_pip, f"{pkg}'s Python metadata does not declare {sorted(missing_pip)}"
    unused = pip - pip_imports - RUNTIME_ONLY
    assert not unused, f"{pkg} declares {sorted(unused)} but never imports them"
    unused_ros = ros - ros_imports - RUNTIME_ONLY_ROS
    assert not unused_ros, (
        f"{pkg}/package.xml declares {sorted(unused_ros)} but never imports them"
    )


def test_bringup_declares_the_packages_its_graph_runs() -> None:
    bringup = SRC / "sango_bringup"
    graph = yaml.safe_load((bringup / "graph.yaml").read_text())
    root = ET.parse(bringup / "package.xml").getroot()
    deps = {e.text for e in root if e.tag == "exec_depend"}
    assert {n["package"] for n in graph["nodes"]} <= deps
    assert not (bringup / "sango_bringup").exists(), "bringup holds no library code"
    for n in graph["nodes"]:
        assert (bringup / "params" / n["params"]).is_file(), n


def test_colcon_order_follows_the_declared_dependencies() -> None:
    """Every ROS package a package.xml names that lives in the workspace comes before it."""
    xmls = {p.parent.name: p for p in SRC.glob("*/package.xml")}
    assert set(xmls) == {
        "sango_msgs_py",
        "sango_sim",
        "sango_grouping",
        "sango_policy",
        "sango_bringup",
        "sango_tools",
    }
    deps = {
        name: {e.text for e in ET.parse(p).getroot() if e.tag == "exec_depend"} & set(xmls)
        for name, p in xmls.items()
    }
    seen: set[str] = set()
    order: list[str] = []
    while len(order) < len(deps):  # a cycle would stop this from finishing
        ready = sorted(n for n in deps if n not in seen and deps[n] <= seen)
        assert ready, f"cycle among {sorted(set(deps) - seen)}"
        seen.update(ready)
        order.extend(ready)
    assert order.index("sango_msgs_py") < order.index("sango_sim") < order.index("sango_bringup")
