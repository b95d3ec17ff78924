# Parameters of policy_node (ros2 run sango_policy policy_node); observation.* sizes are
# read-only: they must match the model.
policy_node:
  ros__parameters:
    policy: ppo               # ppo (the shipped or given model) or greedy (no model needed)
    scenario: env-1           # picks the shipped model (sango_policy/models)
    grouping: true            # false: the without-grouping model; groups are ignored
    model_path: ""            # a model zip instead of the shipped one
    input_timeout_s: 1.0      # STAY when the newest complete step is older than this
    groups_timeout_s: 0.25    # decide without groups when they are this late
    watchdog_hz: 10.0
    view_range_m: 7.0
    publish_cmd_vel: false
    cmd_vel_speed_mps: 0.5
    greedy_clearance_m: 0.6
    executor: single
