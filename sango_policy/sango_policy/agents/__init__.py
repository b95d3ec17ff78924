"""Things that choose king moves, behind one protocol (:mod:`.protocol`): the PPO agent, the
planners and the non-learning baselines; :mod:`.registry` resolves their names."""
