# Session 40's default expert: the default without session 41's growth of the unobserved cells beside the
# map path and the turn in place to look at them (hidden_radius), for the README's before/after figures.
extends: default
hidden_radius: null
