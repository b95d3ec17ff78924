bc_demonstrator: predictive
env_processes: 2
observation:
  move_features: true
