# An ORACLE, the ceiling of policies that imitate PvP: replays the noise-free reversal of
# each placing rollout's own retrieval (robossl_pvp/baselines.py). Nothing to train:
#   robossl experiment=pvp/placing_cpu_baseline model=pvp_reversal_oracle fit=false
name: pvp.reversal_oracle
