# dagger_teach (session 26's recipe) with a clearance-weighted loss: a sample whose guard cylinder, now or
# 0.5 s ahead at its velocity, is within 0.25 m of an obstacle weighs up to 5x (1 + 4 x (1 - gap / 0.25)) in
# the BC likelihood, so that the expert's actions beside obstacles, where the learners' errors end their
# episodes (session 26's seeds collide in 0.18-0.35 of the test episodes, the expert in 0.08), count more than
# open-space flight. The gaps come from the world's primitives at collection (privileged, training only).
# Tried in session 29 (README).
extends: dagger_teach
name: dagger_teach_near
clearance_weight: 4.0
clearance_band: 0.25
