# Easy: a smaller floor, little clutter, nothing that forces vertical avoidance.
scenario: rooms
world:
  clutter:
    pillars: [0, 1]
    boxes: [1, 3]
    tables: [0, 1]
    hanging: [0, 0]
    low: [0, 0]
rooms:
  floor_size: [12.0, 10.0]
  door_width: [1.4, 1.8]
corridor:
  length: 14.0
