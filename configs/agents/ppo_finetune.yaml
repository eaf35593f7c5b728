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
# The imitation's log-std is wide (sigma ~0.54: its NLL fit the expert's spread) and PPO's first
# updates follow a random critic's advantages; both wrecked the DAgger policy (0.30 -> 0.00 success
# over 100k steps). So: explore around the imitated mean with sigma ~0.2, and fit the value head alone
# for the first 20k steps.
init_log_std: -1.6
critic_warmup_steps: 20000
policy:
  features_dim: 128
  net_arch: [64, 64]
ppo:
  learning_rate: 0.00005
  n_steps: 512
  batch_size: 128
  n_epochs: 4
  clip_range: 0.1
  log_std_init: -0.5
eval_freq: 25000
n_eval_episodes: 10
checkpoint_freq: 50000
