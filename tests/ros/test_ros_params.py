"""Parameters come from the config dataclasses; invalid values are refused with a reason at
start (the node exits with status 2) and at runtime (set_parameters fails, nothing applied)."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from std_srvs.srv import Trigger

from sango_grouping import GroupingConfig
from sango_msgs_py.parameters import specs_from_dataclass
from sango_sim.config import SimConfig
from sango_sim_ros.config import SimNodeConfig
from sango_tools.ros_graph import NodeSpec, RosGraph, grouping_node, policy_node, sim_node

pytestmark = pytest.mark.ros


def _value(v: Any) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)


def _set(graph: RosGraph, node: str, **values: Any) -> list[Any]:
    req = SetParameters.Request(
        parameters=[
            Parameter(name=k.replace("__", "."), value=_value(v)) for k, v in values.items()
        ]
    )
    return graph.call(SetParameters, f"/{node}/set_parameters", req).results


def _get(graph: RosGraph, node: str, name: str) -> ParameterValue:
    req = GetParameters.Request(names=[name])
    return graph.call(GetParameters, f"/{node}/get_parameters", req).values[0]


@pytest.fixture(scope="module")
def graph() -> Iterator[RosGraph]:
    g = RosGraph([sim_node(autostart=False), grouping_node(), policy_node(policy="greedy")])
    try:
        g.start()
        g.wait_connected(90.0)
        yield g
    finally:
        g.stop()


def test_specs_follow_the_dataclasses() -> None:
    sim = {s.name: s for s in specs_from_dataclass(SimConfig)}
    assert sim["people.n_dynamic"].doc == "number of people"
    assert sim["world.resolution_m"].read_only and not sim["people.n_dynamic"].read_only
    d = sim["lidar.range_m"].descriptor()
    assert d.floating_point_range[0].from_value == 0.0 and "> 0.0" in d.additional_constraints
    node = {s.name: s for s in specs_from_dataclass(SimNodeConfig)}
    assert "env-1" in node["scenario"].descriptor().additional_constraints
    grouping = {s.name: s for s in specs_from_dataclass(GroupingConfig)}
    assert grouping["eps_m"].doc.startswith("DBSCAN neighbourhood radius")
    # The grouping ranges the docs' table gives are advertised (and so enforced by rclpy).
    eps = grouping["eps_m"].descriptor()
    assert eps.floating_point_range[0].from_value == 0.0 and "> 0.0" in eps.additional_constraints
    assert grouping["min_samples"].descriptor().integer_range[0].from_value == 1
    assert "sklearn" in grouping["backend"].descriptor().additional_constraints


def test_values_that_broke_a_node_later_are_refused_when_set() -> None:
    """A review set them at runtime: dt_s 1e300 was accepted and crashed the sim at the next
    episode (an infinite stamp), 1e-10 gave every step the same stamp; marker_lifetime_s
    3e9 wrapped to a negative lifetime on the wire, and 0 (ROS's "forever") was refused."""
    from sango_grouping_ros.grouping_node import GroupingNodeConfig
    from sango_msgs_py.markers import group_markers
    from sango_sim.errors import ConfigError
    from sango_sim.params import override

    for dt in (1e300, 61.0, 1e-10, 0.0):
        with pytest.raises(ConfigError, match="dt_s must be"):
            override(SimConfig(), {"dt_s": dt})
    assert override(SimConfig(), {"dt_s": 60.0}).dt_s == 60.0
    lifetime = {s.name: s for s in specs_from_dataclass(GroupingNodeConfig)}["marker_lifetime_s"]
    assert lifetime.descriptor().floating_point_range[0].to_value == 2**31 - 1
    with pytest.raises(ValueError, match="marker_lifetime_s"):
        GroupingNodeConfig(marker_lifetime_s=3e9)
    import numpy as np

    from sango_grouping import GroupTracker

    xy = np.array([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]])
    groups = GroupTracker().update(xy, None, np.zeros(2), 0.0)
    zero = GroupingNodeConfig(marker_lifetime_s=0.0).marker_lifetime_s
    drawn = [m for m in group_markers(groups, [], 0, zero).markers if m.action == m.ADD]
    assert drawn and all(m.lifetime.sec == 0 and m.lifetime.nanosec == 0 for m in drawn)


def test_a_field_without_param_metadata_is_refused() -> None:
    """One config convention: every field is declared with sango_sim.params.param."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Plain:
        x: float = 1.0

    with pytest.raises(TypeError, match=r"Plain\.x is not declared"):
        specs_from_dataclass(Plain)


def test_runtime_rejections_name_the_parameter(graph: RosGraph) -> None:
    r = _set(graph, "sim_node", rate_hz=-1.0)[0]
    assert not r.successful and "rate_hz" in r.reason
    r = _set(graph, "sim_node", people__speed_min_mps=5.0)[0]  # > speed_max_mps: cross-field
    assert not r.successful and "speed_min_mps" in r.reason
    r = _set(graph, "sim_node", world__resolution_m=0.5)[0]
    assert not r.successful and "read-only" in r.reason.lower()
    r = _set(graph, "sim_node", scenario="nowhere")[0]
    assert not r.successful
    r = _set(graph, "grouping_node", eps_m=-1.0)[0]
    assert not r.successful and "eps_m" in r.reason
    r = _set(graph, "grouping_node", min_samples=0)[0]
    assert not r.successful and "min_samples" in r.reason
    r = _set(graph, "policy_node", input_timeout_s=0.0)[0]
    assert not r.successful and "input_timeout_s" in r.reason
    r = _set(graph, "policy_node", observation__k_people=3)[0]
    assert not r.successful  # the model's sizes are read-only
    # Valid alone, but no start and goal can be placed that far apart in the world: refused
    # when set (it once passed and crashed the node at the next reset).
    r = _set(graph, "sim_node", agent__min_start_goal_m=1000.0)[0]
    assert not r.successful and "min_start_goal_m" in r.reason
    assert _get(graph, "sim_node", "rate_hz").double_value == 10.0
    assert _get(graph, "grouping_node", "eps_m").double_value == 1.5
    graph.check_alive()


def test_runtime_changes_apply(graph: RosGraph) -> None:
    assert _set(graph, "sim_node", rate_hz=15.0)[0].successful
    assert _get(graph, "sim_node", "rate_hz").double_value == 15.0
    assert _set(graph, "grouping_node", eps_m=1.2, min_samples=2)[0].successful
    assert _get(graph, "grouping_node", "min_samples").integer_value == 2
    assert _set(graph, "sim_node", people__n_dynamic=5)[0].successful
    # The nodes log the change as they apply it, before they reply.
    graph.wait_for(lambda: "apply at the next episode" in graph.log_text("sim_node"), 10, "log")
    graph.wait_for(lambda: "group memory cleared" in graph.log_text("grouping_node"), 10, "log")


def test_a_change_the_next_episode_cannot_use_is_set_back() -> None:
    """A change checked with the next episode's seed, whose seed then changes to one it cannot
    start: the episode starts with the previous parameters, and the node's parameters show
    them again (they kept showing the change the node was not running with)."""
    # On env-1, a 17 m start-goal distance places seeds 0-2, not seed 3 (sango_sim.Simulator).
    g = RosGraph([sim_node(autostart=False, seed=0)])
    try:
        g.start()
        g.wait_connected(90.0)
        before = _get(g, "sim_node", "agent.min_start_goal_m").double_value  # env-1's: 8 m
        assert before < 17.0
        assert _set(g, "sim_node", agent__min_start_goal_m=17.0)[0].successful  # seed 1: fine
        # Slower people, set in the one order that is valid at each step: set back one at a
        # time, speed_min would be back above the new speed_max (a crash, said a review).
        speeds = {
            k: _get(g, "sim_node", f"people.{k}").double_value
            for k in ("speed_min_mps", "speed_max_mps")
        }
        assert speeds["speed_min_mps"] > 0.4
        assert _set(g, "sim_node", people__speed_min_mps=0.2)[0].successful
        assert _set(g, "sim_node", people__speed_max_mps=0.4)[0].successful
        assert _set(g, "sim_node", seed=3)[0].successful
        reply = g.call(Trigger, "/sim_node/reset", Trigger.Request())
        assert reply.success, reply.message
        assert "seed 3" in reply.message
        assert _get(g, "sim_node", "agent.min_start_goal_m").double_value == before
        for k, v in speeds.items():
            assert _get(g, "sim_node", f"people.{k}").double_value == v
        text = g.log_text("sim_node")
        assert "it starts with the previous ones" in text
        assert "parameters set back: " in text and "people.speed_min_mps" in text
        # The next change is checked and applied as usual.
        assert _set(g, "sim_node", agent__min_start_goal_m=12.0)[0].successful
        assert _get(g, "sim_node", "agent.min_start_goal_m").double_value == 12.0
        g.check_alive()
    finally:
        codes = g.stop(timeout_s=30.0)  # a loaded machine can take more than 5 s to stop
    assert codes["sim_node"] == 0


def test_descriptors_are_served(graph: RosGraph) -> None:
    req = DescribeParameters.Request(names=["people.n_dynamic", "executor"])
    d = graph.call(DescribeParameters, "/sim_node/describe_parameters", req).descriptors
    assert d[0].description == "number of people" and d[0].integer_range[0].from_value == 0
    assert d[1].read_only and "events" in d[1].additional_constraints


ROOT = Path(__file__).resolve().parents[2]
BRINGUP = ROOT / "ros_ws" / "src" / "sango_bringup"
# A model trained with observation.move_features (docs/RESULTS.md).
MOVES_MODEL = ROOT / "docs" / "results" / "moves" / "moves-grouping.zip"


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        (sim_node(rate_hz=-5.0), "rate_hz"),
        (sim_node(rate_hz=5), "rate_hz must be a float"),
        (sim_node(**{"people.speed_min_mps": 3.0}), "speed_min_mps"),
        (grouping_node(backend="gpu"), "backend"),
        # Valid values whose world places no start and goal: once a traceback and status 1.
        (sim_node(**{"agent.min_start_goal_m": 1000.0}), "min_start_goal_m"),
        (policy_node(policy="ppo", model_path="/nonexistent/model.zip"), "not found"),
        (policy_node(policy="ppo", model_path="/nonexistent/model.zip"), "model file not found"),
        (
            policy_node(
                policy="ppo", model_path=str(MOVES_MODEL), **{"observation.move_features": False}
            ),
            "observation.move_features=False (trained: True)",
        ),
    ],
)
def test_invalid_start_values_refuse_to_start(spec: Any, needle: str) -> None:
    g = RosGraph([spec])
    try:
        g.start()
        proc = g.procs[spec.node_name]
        code = proc.wait(timeout=90)
        text = g.log_text(spec.node_name)
    finally:
        g.stop()
    assert code == 2, text
    assert "error: " in text and needle in text, text
    assert "Traceback" not in text


CONFIGS = [
    ("sango_sim", "sim_node", "sim.yaml"),
    ("sango_grouping", "grouping_node", "grouping.yaml"),
    ("sango_policy", "policy_node", "policy.yaml"),
]


@pytest.mark.parametrize(("package", "node", "yaml_name"), CONFIGS)
def test_params_yaml_matches_the_dataclass_defaults(
    package: str, node: str, yaml_name: str
) -> None:
    """Each shipped YAML names only real parameters, with their default values."""
    data = yaml.safe_load((BRINGUP / "params" / yaml_name).read_text())
    values = data[node]["ros__parameters"]
    from sango_grouping_ros.grouping_node import GroupingNodeConfig
    from sango_policy_ros.policy_node import PolicyNodeConfig

    specs = {
        "sim_node": specs_from_dataclass(SimNodeConfig),
        "grouping_node": specs_from_dataclass(GroupingNodeConfig)
        + specs_from_dataclass(GroupingConfig),
        "policy_node": specs_from_dataclass(PolicyNodeConfig),
    }[node]
    defaults = {s.name: s.default for s in specs}
    assert set(values) <= set(defaults)
    assert {k: defaults[k] for k in values} == values


def test_a_bad_params_file_or_override_is_one_error_line(tmp_path: Path) -> None:
    """rcl refuses these in rclpy.init, which once gave a 20-line traceback and status 1."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim_node: {ros__parameters: [unclosed\n")
    specs = [
        NodeSpec("sango_sim", "sim_node", {}, params_file=str(bad)),
        NodeSpec("sango_grouping", "grouping_node", {}, params_file=str(tmp_path / "none.yaml")),
    ]
    for spec in specs:
        g = RosGraph([spec])
        try:
            g.start()
            code = g.procs[spec.node_name].wait(timeout=90)
            text = g.log_text(spec.node_name)
        finally:
            g.stop()
        assert code == 2, text
        assert "error: cannot start" in text and "Traceback" not in text, text


def test_a_misspelt_override_is_named_in_a_warning() -> None:
    spec = grouping_node(eps_mm=1.0)  # rclpy ignores overrides the node does not declare
    g = RosGraph([spec])
    try:
        g.start()
        g.wait_connected(90.0)
        g.wait_for(lambda: "eps_mm" in g.log_text("grouping_node"), 10, "the warning")
        assert "name no parameter of this node: eps_mm" in g.log_text("grouping_node")
    finally:
        g.stop()


def test_a_params_file_is_applied() -> None:
    path = BRINGUP / "params" / "grouping.yaml"
    spec = grouping_node(eps_m=1.25)  # a -p override wins over the file
    spec = type(spec)(spec.package, spec.executable, spec.params, params_file=str(path))
    g = RosGraph([spec])
    try:
        g.start()
        g.wait_connected(90.0)
        assert _get(g, "grouping_node", "eps_m").double_value == 1.25
        assert _get(g, "grouping_node", "backend").string_value == "fast"
    finally:
        g.stop()


def test_the_launch_file_and_the_launcher_read_one_graph_description() -> None:
    """No launch_ros here: check sango.launch.py statically, and the launcher's node specs
    against graph.yaml (installed share dir)."""
    from sango_tools.ros_graph import graph_description, node_from_graph, package_share

    tree = ast.parse((BRINGUP / "launch" / "sango.launch.py").read_text())
    assert any(
        isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description"
        for n in tree.body
    )
    text = (BRINGUP / "launch" / "sango.launch.py").read_text()
    assert '"graph.yaml"' in text and "rviz2" in text
    graph = graph_description()
    assert graph == yaml.safe_load((BRINGUP / "graph.yaml").read_text())
    assert "rviz" in graph["arguments"]
    found = {n["package"]: n["executable"] for n in graph["nodes"]}
    assert found == {
        "sango_sim": "sim_node",
        "sango_grouping": "grouping_node",
        "sango_policy": "policy_node",
    }
    share = package_share("sango_bringup")
    assert share is not None and (share / "rviz" / "sango.rviz").is_file()
    for package, node, yaml_name in CONFIGS:
        spec = node_from_graph(node, seed=3)
        assert (spec.package, spec.executable) == (package, node)
        assert spec.params_file == str(share / "params" / yaml_name)
        assert spec.params == {"seed": 3}


def test_the_observation_parameters_default_to_the_models() -> None:
    """A model trained with move features runs with them, no parameter needed."""
    g = RosGraph([policy_node(policy="ppo", model_path=str(MOVES_MODEL))])
    try:
        g.start()
        g.wait_connected(90.0)  # the model loads (torch imported) before the node spins
        assert _get(g, "policy_node", "observation.move_features").bool_value is True
        assert _get(g, "policy_node", "observation.k_people").integer_value == 8
        g.check_alive()
    finally:
        g.stop()
