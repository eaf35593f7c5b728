"""Learning agents: SB3 training, imitation of the FALTER expert (BC, DAgger), evaluation and reports.

The submodules import SB3 and torch; import them directly (``falter_gym.agents.train`` etc.).
"""
