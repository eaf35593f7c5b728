name: ppo_ft_anc41_420k_s0
runs_dir: runs
algo: ppo
env:
  id: falter_gym/Rooms-v0
  config: default
  overrides: {}
  max_episode_steps: null
n_envs: 2
vec_env: subproc
total_timesteps: 420000
seed: 0
normalize_state: true
policy:
  features_dim: 128
  cnn: nature
  net_arch:
  - 64
  - 64
  frame_stack: 1
  memory_map: 48
  memory_trail: false
  action_bins: 0
  lstm_hidden: 0
ppo:
  learning_rate: 1.0e-05
  batch_size: 128
  gamma: 0.99
  n_steps: 512
  n_epochs: 4
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -0.5
  target_kl: 0.01
off_policy:
  learning_rate: 0.0003
  batch_size: 128
  gamma: 0.99
  buffer_size: 50000
  learning_starts: 1000
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
eval_freq: 52500
n_eval_episodes: 10
checkpoint_freq: 52500
init_from: runs/dagger_teach41_s0/model.zip
init_log_std: -1.6
critic_warmup_steps: 20000
anchor:
  dataset: runs/dagger_teach41_s0/dataset.npz
  steps: 2
  batch_size: 128
  learning_rate: 1.0e-05
  online_expert: null
  online_fraction: 0.5
  online_capacity: 100000
  forward_expectile: 0.5
  mode_weight: 0.0
replay:
  episodes: null
  fraction: 0.5
progress_bar: true
device: cpu
torch_threads: 1
