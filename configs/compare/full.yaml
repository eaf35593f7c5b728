# The measured result of the agents issue: expert, random, BC, DAgger, PPO from scratch and PPO
# fine-tuned from DAgger on the same 100 held-out Rooms-v0 episodes. Trains first (README, "Agents").
# dagger+ppo is the fine-tuning run's 100k-step checkpoint: on 30 validation worlds (test-split seeds
# 1.5e6 + k, `falter evaluate --offset 500000 --episodes 30`) it scored 0.40 success, against 0.33 at
# 50k, 0.27 at 150k, 0.33 at 200k, 0.17 at 250k, 0.30 at 300k, 0.13 at 400k and 0.37 for the DAgger
# model it started from.
name: full
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: random, policy: random}
  - {name: bc, policy: runs/bc/model.zip}
  - {name: dagger, policy: runs/dagger/model.zip}
  - {name: ppo, policy: runs/ppo/model.zip}
  - {name: dagger+ppo, policy: runs/ppo_finetune/checkpoints/rl_model_100000_steps.zip}
  - {name: dagger 4 frames, policy: runs/dagger4/model.zip}   # policy.frame_stack=4
training_runs: [runs/bc, runs/dagger, runs/ppo, runs/ppo_finetune, runs/dagger4]
workers: 2
videos: false
trajectory_episodes: 4
