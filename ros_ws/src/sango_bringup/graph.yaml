# The SANGO graph, described once. launch/sango.launch.py (ros2 launch) and the Python
# launcher of sango_tools (sango demo, sango bench ros, the ROS tests) both read this file
# from the installed package (share/sango_bringup/graph.yaml).
#
# arguments: launch arguments with their defaults; a node's `args` are passed to it as
#   parameters of the same name (after its params file, so they win).
# nodes: one entry per node process: ROS package, executable (`ros2 run PACKAGE EXECUTABLE`),
#   node name, parameter file under share/sango_bringup/params, and the arguments it takes.
arguments:
  namespace: {default: "", doc: "namespace of the graph"}
  scenario: {default: "env-1", doc: "a name from `sango scenarios` (world and shipped model)"}
  grouping: {default: "true", doc: "SANGO with groups; false runs the without-grouping model"}
  policy: {default: "ppo", doc: "ppo (shipped or given model) or greedy (no model needed)"}
  rate_hz: {default: "10.0", doc: "simulator steps per second"}
  rviz: {default: "false", doc: "start rviz2 with rviz/sango.rviz (full ROS installs)"}
nodes:
  - name: sim_node
    package: sango_sim
    executable: sim_node
    params: sim.yaml
    args: [scenario, rate_hz]
  - name: grouping_node
    package: sango_grouping
    executable: grouping_node
    params: grouping.yaml
    args: []
  - name: policy_node
    package: sango_policy
    executable: policy_node
    params: policy.yaml
    args: [scenario, grouping, policy]
