name: dagger_long_map11_s2
runs_dir: /work/main/runs
method: dagger
env:
  id: falter_gym/Rooms-v0
  config: default
  overrides: {}
  max_episode_steps: null
expert: default
seed: 2
policy:
  features_dim: 128
  net_arch:
  - 64
  - 64
  frame_stack: 1
  memory_map: 48
  action_bins: 0
ppo:
  learning_rate: 0.0003
  batch_size: 128
  gamma: 0.99
  n_steps: 512
  n_epochs: 4
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -0.5
expert_episodes: 200
dataset: null
rounds: 12
episodes_per_round: 100
beta0: 0.5
beta_decay: 0.5
epochs: 5
batch_size: 256
learning_rate: 0.0003
ent_weight: 0.001
weight_decay: 0.0001
select_best_epoch: true
validation_episodes: 10
max_episode_steps: 450
device: cpu
torch_threads: 2
