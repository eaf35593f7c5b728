# A DAgger teacher (session 27): configs/expert/teacher.yaml's wide height tolerance in the nominal band
# only. Under `teacher` (0.3 m in every band) a learner flew on at 1.0 m under hanging obstacles whose
# lower edges lie at 1.0-1.3 m: the band at 0.7 m is checked only band_half (0.25 m) above and below,
# and 10 of the 23 collisions of the teacher-taught seed 0 on the 100 test episodes were with hanging
# obstacles, most in band 1 (`falter trace 1000000 --episodes 100 --every 100000
# --policy runs/dagger_teach_s0/model.zip`, README "Session 27").
# Here the bands under hanging and over low obstacles keep the default preset's 0.08 m.
# default_s38: the default without session 39's keys, which taught the README's DAgger models.
extends: default_s38
nominal_height_tolerance: 0.3
