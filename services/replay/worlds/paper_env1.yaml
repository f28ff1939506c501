# Environment I of the paper (Sec. VI.C, Figs. 1, 5, 6a): an L-shaped route around a corner.
# Corridor 1 runs along +x (inner faces y = 0 .. 1.6), corridor 2 along +y (x = 5.0 .. 6.6).
# The wall the robot FACES while turning (outer wall x = 6.6) is plain paint: no features.
# Feature-rich walls lie behind and beside the approach (start wall, both walls of corridor 1),
# on the inner wall of corridor 2 and on its far wall.
# The distance-optimal route (world route) hugs the inner corner (5.0, 1.6) while looking at the
# plain wall; the feature-aware route backs into the corner looking at corridor 1, then turns.
name: paper_env1
notes: >
  Shortest disc route (radius 0.213 m) from start to goal is about 9.23 m as in the paper.
  Walls 0.1 m thick, 2.0 m high; centrelines are 0.05 m outside the inner faces.
bounds: [-0.5, -0.5, 7.1, 7.6]
textures:
  wall_rich: {kind: photo, image: brick, tile: [0.9, 0.9]}
  wall_gravel: {kind: photo, image: gravel, tile: [0.8, 0.8]}
floor: {texture: floor_yellow}
lights:
  ambient: 0.55
  points:
    - {x: 1.5, y: 0.8, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 4.5, y: 0.8, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 5.8, y: 3.0, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 5.8, y: 6.0, z: 2.4, intensity: 0.5, falloff: 3.0}
walls:
  - {from: [-0.05, -0.05], to: [6.65, -0.05], thickness: 0.1, height: 2.0, texture: wall_rich}      # south, corridor 1
  - {from: [-0.05, -0.05], to: [-0.05, 1.65], thickness: 0.1, height: 2.0, texture: wall_gravel}   # start end wall
  - {from: [-0.05, 1.65], to: [4.95, 1.65], thickness: 0.1, height: 2.0, texture: wall_rich}       # north, corridor 1 (inner)
  - {from: [4.95, 1.65], to: [4.95, 7.07], thickness: 0.1, height: 2.0, texture: wall_gravel}      # inner wall, corridor 2
  - {from: [6.65, -0.05], to: [6.65, 7.07], thickness: 0.1, height: 2.0, texture: paint_beige}     # outer wall: FEATURELESS
  - {from: [4.95, 7.07], to: [6.65, 7.07], thickness: 0.1, height: 2.0, texture: wall_rich}        # far wall, corridor 2
posters:
  - {x: 0.0, y: 0.8, theta: 0.0, width: 1.2, height: 1.2, z: 0.1, texture: astronaut}       # on the start wall, facing +x
  - {x: 1.5, y: 0.0, theta: 1.5708, width: 1.2, height: 0.8, z: 0.15, texture: coffee}     # south wall, facing +y
  - {x: 3.6, y: 0.0, theta: 1.5708, width: 1.2, height: 0.8, z: 0.15, texture: rocket}
  - {x: 2.5, y: 1.6, theta: -1.5708, width: 1.2, height: 0.8, z: 0.15, texture: chelsea}  # north wall, facing -y
  - {x: 5.0, y: 3.5, theta: 0.0, width: 1.2, height: 0.9, z: 0.15, texture: poster_3}      # inner wall of corridor 2, facing +x
  - {x: 5.8, y: 7.02, theta: -1.5708, width: 1.2, height: 1.0, z: 0.1, texture: astronaut}   # far wall, facing -y
robot:
  start: {x: 0.8, y: 0.8, theta: 0.0}
goals:
  goal: {x: 5.8, y: 6.22, theta: 1.5708}
waypoints:
  # the feature-aware drive (replay.world_check, make bench-vslam): turn clockwise to face the start wall,
  # back along corridor 1 into the corner looking at it, turn clockwise looking at the textured inner
  # walls, then forward up corridor 2. Consecutive waypoints at one position turn in place (the short way).
  detour: [[0.8, 0.8, 0.0], [0.8, 0.8, -1.5708], [0.8, 0.8, 3.1416], [5.8, 0.8, 3.1416], [5.8, 0.8, 1.5708],
           [5.8, 6.22, 1.5708]]
