# SAC on Rooms-v0 (replay buffer of depth images: 50k transitions ~ 0.3 GB).
name: sac
algo: sac
env:
  id: falter_gym/Rooms-v0
  config: default
n_envs: 1
vec_env: dummy
total_timesteps: 100000
seed: 0
policy:
  features_dim: 128
  net_arch: [64, 64]
off_policy:
  learning_rate: 0.0003
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
eval_freq: 20000
n_eval_episodes: 10
checkpoint_freq: 25000
