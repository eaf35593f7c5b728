"""Baseline policies: the FALTER expert (thesis ch. 6 and 8)."""

from falter_gym.baselines.expert import Camera, ExpertConfig, ExpertMemory, FalterExpert, load_expert_config

__all__ = ["Camera", "ExpertConfig", "ExpertMemory", "FalterExpert", "load_expert_config"]
