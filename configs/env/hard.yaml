# Hard: a larger floor, dense clutter, spanning hanging/low obstacles, and Kinect noise.
scenario: rooms
world:
  clutter:
    pillars: [3, 6]
    boxes: [6, 10]
    tables: [1, 3]
    hanging: [2, 4]
    low: [1, 3]
    span_probability: 0.7
rooms:
  floor_size: [20.0, 14.0]
  door_width: [1.2, 1.3]
corridor:
  length: 28.0
sensor:
  noise: true
