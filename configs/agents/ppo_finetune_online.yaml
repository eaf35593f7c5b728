# Session 33: session 32's anchored fine-tuning (ppo_finetune_anchored: 2 Adam steps of 128 samples at 1e-5
# after each PPO update, toward the DAgger run's dataset) with the anchor's minibatches half from the
# fine-tuning's own rollout states, labelled by DAgger's teacher running alongside in each training env
# (anchor.online_expert: falter_gym.agents.labels.ExpertLabels; the most recent 100k labelled states kept):
# DAgger's relabelling continued where PPO takes the policy, so the anchor also holds it at the states it
# visits now, not only at those of the DAgger rounds.
# `falter train ppo_finetune_online name=ppo_ft_onl_sN seed=N init_from=runs/dagger_teach_sN/model.zip
#  anchor.dataset=runs/dagger_teach_sN/dataset.npz`
extends: ppo_finetune_anchored
name: ppo_finetune_online
anchor:
  online_expert: teacher
  online_fraction: 0.5
