# The agents table of configs/compare/agents.yaml on ten times the episodes (session 38): the same policies,
# the same training runs, evaluated on 1000 held-out Rooms-v0 episodes (seeds 10^6 .. 10^6+999; the first
# 100 are agents.yaml's). On 100 episodes a success rate's 95 % interval is about +-0.08 wide, which is
# wider than the distance between the best learned agent and 90 % of the expert; 1000 episodes narrow it to
# about +-0.03. Train the runs first (README, "Measured: expert versus learned agents"), then
# `falter compare agents_1000` (~30 min on 2 cores); the committed report is docs/results/agents_1000/.
extends: agents
name: agents_1000
episodes: 1000
