# The README's first command: the expert, random actions and the shipped learned model on the same
# held-out Rooms-v0 episodes (a few minutes on 2 cores).
name: quick
out_dir: runs
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 6
policies:
  - {name: expert, policy: expert}
  - {name: random, policy: random}
  - {name: dagger + ppo, policy: models/ppo_ft_anc41_420k/model.zip}   # shipped: models/README.md
workers: 2
videos: true
trajectory_episodes: 2
