bc_demonstrator: predictive
env_processes: 1
observation:
  move_features: true
