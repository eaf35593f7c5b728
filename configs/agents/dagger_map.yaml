# DAgger from the FALTER expert, as configs/agents/dagger.yaml, with the expert's obstacle memory as a second
# image (falter_gym.agents.memory: 3 height bands, 48x48 px at 0.1 m, heading up) beside the depth frame.
name: dagger_map
method: dagger
env:
  id: falter_gym/Rooms-v0
  config: default
expert: default
seed: 0
policy:
  features_dim: 128
  net_arch: [64, 64]
  memory_map: 48
expert_episodes: 60
rounds: 8
episodes_per_round: 30
beta0: 0.5
beta_decay: 0.5
epochs: 12
batch_size: 256
learning_rate: 0.0003
weight_decay: 0.0001
select_best_epoch: true
validation_episodes: 4
# Collected episodes stop here: the expert's successful episodes take 45-400 steps, and a stuck expert's
# 1500-step timeouts (brake-and-turn spinning) would otherwise fill most of the dataset.
max_episode_steps: 450
