"""``sango bench ros``: closed-loop latency of the sim -> grouping -> policy -> sim graph.

The sim node stamps each step with its simulated time and notes the wall time it published
it; the policy answers a step with ``cmd_move`` plus a ``cmd_move/stamp`` echo of the step's
stamp, and the latency of a cycle is the time from the sim publishing step k to the sim
receiving the echo for step k (measured in the sim process, one clock). A cycle is missed
when the sim's next tick finds no command and applies STAY. The sim runs at ``rate_hz``
(timer mode, not lockstep) on ``world-1`` with ``dynamic`` people; the numbers come from the
sim node's ``~/loop_stats`` after ``cycles`` steps.
"""

from __future__ import annotations

import json
from typing import Any

from sango_msgs_py import names

SCENARIO = "world-1"
WARMUP_CYCLES = 50


def run_ros_bench(
    dynamic: int,
    cycles: int,
    executor: str = "single",
    rate_hz: float = 50.0,
    scenario: str = SCENARIO,
    policy: str | None = None,
) -> dict[str, Any]:
    """The benchmark keys (docs/ROS.md): ``{"cycles", "dynamic", "p50_ms", "p99_ms", "missed",
    "rate_hz"}`` plus what was measured how (executor, policy, scenario, max and mean latency).

    ``policy`` None runs the shipped model for the scenario, else the greedy fallback.
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_msgs.msg import String
    from std_srvs.srv import SetBool

    from sango_policy.models import shipped_model_path
    from sango_tools.ros_graph import RosGraph, node_from_graph

    if dynamic < 0 or cycles < 1:
        raise ValueError(f"need dynamic >= 0 and cycles >= 1, got {dynamic}, {cycles}")
    if policy is None:
        policy = "ppo" if shipped_model_path(scenario, True) is not None else "greedy"
    tau = cycles + WARMUP_CYCLES + 100  # one episode for the whole run where possible
    sim_params: dict[str, Any] = {"people.n_dynamic": int(dynamic), "tau": tau}
    graph = RosGraph([
        node_from_graph("sim_node", scenario=scenario, autostart=False, rate_hz=float(rate_hz),
                        executor=executor, **sim_params),
        node_from_graph("grouping_node", executor=executor),
        node_from_graph("policy_node", policy=policy, scenario=scenario, executor=executor),
    ])  # fmt: skip
    stats: dict[str, Any] = {}

    def on_stats(msg: String) -> None:
        stats.clear()
        stats.update(json.loads(msg.data))

    node = f"/{names.SIM_NODE}"
    try:
        graph.start()
        graph.wait_connected(timeout_s=120.0)
        for n in (WARMUP_CYCLES, cycles):
            req = SetParameters.Request(
                parameters=[
                    Parameter(
                        name="pause_after_steps",
                        value=ParameterValue(
                            type=ParameterType.PARAMETER_INTEGER, integer_value=n
                        ),
                    )
                ]
            )
            if not graph.call(SetParameters, f"{node}/set_parameters", req).results[0].successful:
                raise RuntimeError("sim_node refused pause_after_steps")
            graph.call(SetBool, f"{node}/pause", SetBool.Request(data=False))  # clears stats
            # A new subscription for each run: a report the sim sent before the unpause (the
            # last run's, which could pass for this one's end) never reaches it.
            stats.clear()
            with graph.subscription(String, names.SIM_LOOP_STATS, on_stats):

                def done(n: int = n) -> bool:
                    return bool(stats.get("steps", 0) >= n and not stats["running"])

                graph.wait_for(done, 60.0 + 3.0 * n / rate_hz, f"{n} cycles")
                result = dict(stats)
    finally:
        graph.stop()
    return {
        "cycles": int(result["steps"]),
        "dynamic": int(dynamic),
        "p50_ms": result["p50_ms"],
        "p99_ms": result["p99_ms"],
        "missed": int(result["missed"]),
        "rate_hz": float(result["rate_hz"]),
        "target_rate_hz": float(rate_hz),
        "max_ms": result["max_ms"],
        "wall_rate_hz": float(result["wall_rate_hz"]),
        "episodes_started": int(result["episodes_started"]),
        "sim_step_p50_ms": result["step_p50_ms"],
        "sim_step_p99_ms": result["step_p99_ms"],
        "late": int(result["late"]),
        "executor": executor,
        "policy": policy,
        "scenario": scenario,
    }
