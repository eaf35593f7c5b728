# The agents issue's measured result with the current recipes (sessions 34-42): expert, random, BC, DAgger,
# PPO from scratch and PPO fine-tuned from DAgger, every learned row trained on this project's 2-core hosts,
# one job at a time, evaluated on the same 100 held-out Rooms-v0 episodes (offset 0) as
# configs/compare/full.yaml (session 10's table, older teacher) and configs/compare/session32.yaml.
# DAgger is session 26's teacher-taught recipe taught by session 42's teacher, the current default with the
# wider height tolerance (configs/agents/dagger_teach_s41.yaml), and its PPO fine-tuning session 32's anchored
# recipe (configs/agents/ppo_finetune_anchored.yaml); the "old teacher" rows are the same recipes taught by
# configs/expert/teacher.yaml (session 38's default keys), plus session 33's fine-tuning with the teacher
# labelling the fine-tuning's own states too (configs/agents/ppo_finetune_online.yaml); BC (configs/agents/bc.yaml,
# 40 expert episodes) and PPO from scratch (configs/agents/ppo.yaml, 400k steps: no expert in it). Training
# seed 0 throughout (IQM over seeds: configs/compare/session32.yaml). The runs are not shipped: train them
# first (README, "Measured: expert versus learned agents"), then `falter compare agents`; the committed
# report (docs/results/agents/) is the README's block `results`.
name: agents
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
  - {name: ppo from scratch, policy: runs/ppo/model.zip}
  - {name: dagger, policy: runs/dagger_teach41_s0/model.zip}
  - {name: "dagger + ppo (anchored)", policy: runs/ppo_ft_anc41_s0/model.zip}
  - {name: "dagger (old teacher)", policy: runs/dagger_teach_s0/model.zip}
  - {name: "dagger (old teacher) + ppo (anchored)", policy: runs/ppo_ft_anc2_s0/model.zip}
  - {name: "dagger (old teacher) + ppo (anchored, online labels)", policy: runs/ppo_ft_onl_s0/model.zip}
training_runs: [runs/bc, runs/ppo, runs/dagger_teach41_s0, runs/ppo_ft_anc41_s0, runs/dagger_teach_s0,
  runs/ppo_ft_anc2_s0, runs/ppo_ft_onl_s0]
workers: 2
videos: false
trajectory_episodes: 4
