name: ppo_finetune
runs_dir: runs
algo: ppo
env:
  id: falter_gym/Rooms-v0
  config: default
  overrides: {}
  max_episode_steps: null
n_envs: 2
vec_env: subproc
total_timesteps: 100000
seed: 0
normalize_state: true
policy:
  features_dim: 128
  net_arch:
  - 64
  - 64
  frame_stack: 1
ppo:
  learning_rate: 5.0e-05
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
off_policy:
  learning_rate: 0.0003
  batch_size: 128
  gamma: 0.99
  buffer_size: 50000
  learning_starts: 1000
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
eval_freq: 25000
n_eval_episodes: 10
checkpoint_freq: 50000
init_from: runs/dagger/model.zip
init_log_std: -1.6
critic_warmup_steps: 20000
progress_bar: true
device: cpu
torch_threads: 1
