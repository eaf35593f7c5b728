# DAgger with most of the 60-minute training budget spent on data: 200 expert episodes, then 12 rounds
# of 100 learner-driven episodes. The small runs (configs/agents/dagger.yaml: 60 + 8 x 30 episodes,
# 12 epochs, ~12 min) overfit: the held-out action error stops falling after ~6 epochs while the loss
# keeps falling, so this run trades epochs per round for episodes.
name: dagger_long
method: dagger
env:
  id: falter_gym/Rooms-v0
  config: default
expert: default
seed: 0
policy:
  features_dim: 128
  net_arch: [64, 64]
expert_episodes: 200
rounds: 12
episodes_per_round: 100
beta0: 0.5
beta_decay: 0.5
epochs: 5
batch_size: 256
learning_rate: 0.0003
weight_decay: 0.0001
select_best_epoch: true
validation_episodes: 10
max_episode_steps: 450
# The collection workers run one torch thread each; the fitting between rounds has both cores.
torch_threads: 2
