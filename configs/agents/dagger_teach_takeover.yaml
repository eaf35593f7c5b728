# dagger_teach (session 26's recipe) where the expert takes the controls from the learner in its rollouts
# for 1 s (15 steps) once the copter's guard cylinder, now or 0.5 s ahead at its velocity, comes within
# 0.05 m of an obstacle (falter_gym.agents.imitate.Takeover, HG-DAgger's intervention): the learner's
# episode goes on past the collision it was heading for. Tried in session 28 (README).
extends: dagger_teach
name: dagger_teach_takeover
takeover_clearance: 0.05
