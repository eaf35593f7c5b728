# Default difficulty of falter_gym/Rooms-v0 (and Corridor-v0). Every key is documented in
# falter_gym/envs/config.py (EnvConfig) and falter_gym/envs/generation.py (WorldConfig, ClutterConfig).
scenario: rooms
world:
  clutter:
    pillars: [1, 3]
    boxes: [3, 6]
    tables: [0, 2]
    hanging: [1, 2]
    low: [0, 2]
rooms:
  floor_size: [16.0, 12.0]
sensor:
  width: 64
  height: 48
max_speed: 1.5
