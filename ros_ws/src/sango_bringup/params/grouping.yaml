# Parameters of grouping_node (ros2 run sango_grouping grouping_node): GroupingConfig's
# fields and the node's own.
grouping_node:
  ros__parameters:
    vicinity_m: 7.0           # only people this close to the robot are grouped
    eps_m: 1.5                # DBSCAN neighbourhood radius
    min_samples: 3            # a core needs this many people within eps_m (itself included)
    use_velocity: false
    velocity_weight_s: 1.0
    forget_after_s: 2.0       # sim seconds a group is remembered after it was last seen
    match_distance_m: 1.5
    backend: fast             # or sklearn
    marker_lifetime_s: 1.0
    sync_slop_s: 0.0
    executor: single
