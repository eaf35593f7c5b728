# PPO from scratch on Rooms-v0: MultiInputPolicy (NatureCNN on depth + MLP on state), 2 subprocess envs.
name: ppo
algo: ppo
env:
  id: falter_gym/Rooms-v0
  config: default
n_envs: 2
vec_env: subproc
total_timesteps: 400000
seed: 0
normalize_state: true
policy:
  features_dim: 128
  net_arch: [64, 64]
ppo:
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 128
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -0.5
eval_freq: 25000
n_eval_episodes: 10
checkpoint_freq: 50000
