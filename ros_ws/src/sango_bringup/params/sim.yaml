# Parameters of sim_node (ros2 run sango_sim sim_node --ros-args --params-file ...).
# Every SimNodeConfig field is a parameter; so is every SimConfig field under its dotted name
# (people.n_dynamic, lidar.range_m, agent.step_cells, ...), defaulting to the scenario's value.
# Values left out keep their defaults; docs/ROS.md lists them all.
sim_node:
  ros__parameters:
    scenario: env-1           # a name from `sango scenarios` (read-only)
    seed: 0                   # first episode's seed; each later episode uses the next one
    rate_hz: 10.0             # steps per second; a step without a fresh cmd_move applies STAY
    step_on_command: false    # lockstep: step as soon as the policy answers
    episode_start_delay_s: 0.5
    auto_reset: true
    max_episodes: 0           # 0: run forever
    autostart: true
    publish_clock: true
    executor: single          # or events (rclpy's experimental EventsExecutor)
    # people:
    #   n_dynamic: 30         # scenario override, applied from the next episode
