# PPO fine-tuning of session 26's DAgger recipe with replay of hard worlds (session 32): ppo_finetune_teach
# (1e-5, target_kl 0.01, the memory image), and half of the training resets fly again one of the training
# worlds where the DAgger model failed, so the updates see more of the situations it fails in. The worlds
# come from an evaluation of the DAgger model on 300 training worlds outside the run's own first ones:
# `falter evaluate --policy runs/dagger_teach_sN/model.zip --split train --offset N*100000+50000
#  --episodes 300 --workers 2 --out runs/dagger_teach_sN/train_eval.json`
# Measured (README, "Session 32"): seed 0's DAgger model failed 114 of those 300 worlds; fine-tuned with
# their replay (11.9 min) it fell from 0.705 to 0.550 success on 200 validation worlds (collision 0.285 to
# 0.410); its rollouts' mean episode reward stayed at 0.1-3.5 (the same seed's anchored run without replay:
# 3.7-9.0). Not in the recipe.
# `falter train ppo_finetune_replay name=ppo_ft_rep_sN seed=N init_from=runs/dagger_teach_sN/model.zip
#  replay.episodes=runs/dagger_teach_sN/train_eval.json`
extends: ppo_finetune_teach
name: ppo_finetune_replay
replay:
  episodes: runs/dagger_teach_s0/train_eval.json
  fraction: 0.5
