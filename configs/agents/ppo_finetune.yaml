# PPO fine-tuning of the DAgger model (falter imitate dagger writes runs/dagger/model.zip).
name: ppo_finetune
algo: ppo
env:
  id: falter_gym/Rooms-v0
  config: default
n_envs: 2
vec_env: subproc
total_timesteps: 100000
seed: 0
init_from: runs/dagger/model.zip
policy:
  features_dim: 128
  net_arch: [64, 64]
ppo:
  learning_rate: 0.0001
  n_steps: 512
  batch_size: 128
  n_epochs: 4
  clip_range: 0.1
  log_std_init: -0.5
eval_freq: 25000
n_eval_episodes: 10
checkpoint_freq: 50000
