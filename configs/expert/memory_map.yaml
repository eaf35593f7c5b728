# The mapping that the memory image of learned policies shows (falter_gym/agents/memory.py: policies with
# policy.memory_map). Only the mapping keys matter there (the image is the memory, not the planner's
# decisions). Its band count is the image's channel count, a contract of every model trained with a
# memory map: it keeps session 8's three bands (lowest first in the image: 0.7, 1.5, 2.3 m) while the
# expert's default preset plans with a fourth at 2.55 m (session 9).
planner: mapping
use_floor_map: true
map_resolution: 0.1
map_extent: 64.0
band_centres: [1.5, 0.7, 2.3]
band_half: 0.25
map_min_hits: 2
map_skip_near: true
min_blob_area: 0.002
