# A DAgger teacher (session 27): configs/expert/teacher.yaml's 0.3 m height tolerance in the nominal band,
# and in the bands under hanging and over low obstacles (checked only band_half, 0.25 m, above and below)
# full speed within the default's 0.08 m, no horizontal motion beyond 0.3 m and a linear slowdown between:
# smooth labels where teacher_nominal.yaml labels a stop and teacher.yaml flight on at full speed (10 of
# the 23 collisions of the teacher-taught seed 0 on the 100 test episodes were with hanging obstacles,
# most in band 1: `falter trace 1000000 --episodes 100 --every 100000
# --policy runs/dagger_teach_s0/model.zip`, README "Session 27").
extends: teacher_nominal
height_slowdown: 0.3
