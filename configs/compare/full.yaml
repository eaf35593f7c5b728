# The measured result of the agents issue: expert, random, BC, DAgger (three training seeds: IQM over
# them), PPO from scratch, PPO fine-tuned from DAgger and DAgger with the expert's obstacle memory as a
# second image, DAgger with 5x the episodes (configs/agents/dagger_long.yaml, 30 min; three training seeds)
# and the ensemble of two of its seeds (their mean action: 53 min of training in all), DAgger with
# twice dagger_long's learner episodes (configs/agents/dagger_xl.yaml, 46 min), dagger_long taught by
# session 9's expert (looks, observed_height_change; the other imitation rows by session 5-8's) and by session
# 10's (tube along the path, own route after a stall, height_tolerance 0.08), on the same
# 100 held-out Rooms-v0 episodes. Trains first (README, "Agents").
# dagger+ppo is the fine-tuning run's 150k-step checkpoint: on 30 validation worlds (test-split seeds
# 1.5e6 + k, `falter evaluate --offset 500000 --episodes 30`) it scored 0.20 success, against 0.10 at
# 50k, 0.17 at 100k and 0.23 for the DAgger model it started from.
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
  - {name: dagger, policy: runs/dagger/model.zip, other_seeds: [runs/dagger_s1/model.zip, runs/dagger_s2/model.zip]}
  - {name: ppo, policy: runs/ppo/model.zip}
  - {name: dagger+ppo, policy: runs/ppo_finetune/checkpoints/rl_model_150000_steps.zip}
  - {name: dagger memory map, policy: runs/dagger_map/model.zip}   # policy.memory_map=48
  - {name: dagger long, policy: runs/dagger_long/model.zip, other_seeds: [runs/dagger_long_s1/model.zip, runs/dagger_long_s2/model.zip]}   # 200 expert + 12 x 100 learner episodes
  - {name: dagger long x2, policy: 'ensemble:runs/dagger_long/model.zip,runs/dagger_long_s1/model.zip'}   # the mean action of seeds 0 and 1
  - {name: dagger xl, policy: runs/dagger_xl/model.zip}   # 200 expert + 12 x 200 learner episodes
  - {name: dagger long (expert s9), policy: runs/dagger_long_e9/model.zip}   # dagger_long taught by session 9's expert
  - {name: dagger long (expert s10), policy: runs/dagger_long_e10/model.zip}   # dagger_long taught by session 10's expert
training_runs: [runs/bc, runs/dagger, runs/ppo, runs/ppo_finetune, runs/dagger_map, runs/dagger_long, runs/dagger_xl, runs/dagger_long_e9, runs/dagger_long_e10]
workers: 2
videos: false
trajectory_episodes: 4
