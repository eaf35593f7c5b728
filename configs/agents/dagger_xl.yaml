# dagger_long with twice the learner-driven data in the same number of rounds (200 expert episodes,
# then 12 rounds of 200 learner-driven episodes), for the rest of the 60-minute training budget: is more
# DAgger data worth more than an ensemble of two dagger_long runs (`dagger long x2`, 53 min)?
# About 50 min on 2 cores: the fitting (5 epochs over the aggregated data after every round) dominates.
name: dagger_xl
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
episodes_per_round: 200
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
