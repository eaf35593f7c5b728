# PPO fine-tuning of session 26's DAgger recipe with replay of hard worlds (session 32): ppo_finetune_teach
# (1e-5, target_kl 0.01, the memory image), and half of the training resets fly again one of the training
# worlds where the DAgger model failed, so the updates see more of the situations it fails in. The worlds
# come from an evaluation of the DAgger model on 300 training worlds outside the run's own first ones:
# `falter evaluate --policy runs/dagger_teach_sN/model.zip --split train --offset N*100000+50000
#  --episodes 300 --workers 2 --out runs/dagger_teach_sN/train_eval.json`
# `falter train ppo_finetune_replay name=ppo_ft_rep_sN seed=N init_from=runs/dagger_teach_sN/model.zip
#  replay.episodes=runs/dagger_teach_sN/train_eval.json`
extends: ppo_finetune_teach
name: ppo_finetune_replay
replay:
  episodes: runs/dagger_teach_s0/train_eval.json
  fraction: 0.5
