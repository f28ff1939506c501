# Environment II of the paper (Sec. VI.C, Fig. 6b): a corridor, then a sharp turn through a doorway.
# Corridor A runs along +x (inner faces y = 0 .. 1.8, x = 0 .. 8.5). A doorway (x = 7.3 .. 8.2) in its
# north wall leads into room B (x = 1.5 .. 8.5, y = 1.9 .. 6.5), where the goal is.
# The wall the robot FACES when it reaches the doorway (the east wall x = 8.5, which is also room B's
# east wall) is plain paint. The corridor's south wall is plain except a feature-rich poster part way
# along and a small picture before the doorway; its north wall and the start wall are textured; room B's north and west walls are textured.
# A textured partition in room B faces the doorway (seen when going through it, not from the
# corridor). The near door jamb is a textured door frame, seen from the doorway and room B; the far jamb, which
# the approaching robot sees, is plain.
name: paper_env2
notes: >
  Shortest disc route (radius 0.213 m) from start to goal is about 12.8 m as in the paper.
  Walls 0.1 m thick, 2.0 m high; centrelines are 0.05 m outside the inner faces.
bounds: [-0.5, -0.5, 9.0, 7.0]
textures:
  wall_rich: {kind: photo, image: brick, tile: [0.9, 0.9]}
  wall_gravel: {kind: photo, image: gravel, tile: [0.8, 0.8]}
  door_frame: {kind: checker, colours: [[60, 40, 30], [200, 170, 120]], square: 0.05}
floor: {texture: floor_yellow}
lights:
  ambient: 0.55
  points:
    - {x: 2.0, y: 0.9, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 6.0, y: 0.9, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 6.5, y: 4.0, z: 2.4, intensity: 0.5, falloff: 3.0}
    - {x: 3.5, y: 4.5, z: 2.4, intensity: 0.5, falloff: 3.0}
walls:
  - {from: [-0.05, -0.05], to: [8.55, -0.05], thickness: 0.1, height: 2.0, texture: paint_white}     # corridor south wall: plain
  - {from: [-0.05, -0.05], to: [-0.05, 1.85], thickness: 0.1, height: 2.0, texture: wall_gravel}     # start wall
  - {from: [-0.05, 1.85], to: [7.25, 1.85], thickness: 0.1, height: 2.0, texture: wall_rich, texture_caps: door_frame}  # corridor north wall, up to the doorway (near jamb)
  - {from: [8.25, 1.85], to: [8.55, 1.85], thickness: 0.1, height: 2.0, texture: paint_beige}       # far jamb: plain
  - {from: [8.55, -0.05], to: [8.55, 6.55], thickness: 0.1, height: 2.0, texture: paint_beige}       # east wall: FEATURELESS
  - {from: [1.45, 6.55], to: [8.55, 6.55], thickness: 0.1, height: 2.0, texture: wall_rich}          # room B north wall
  - {from: [1.45, 1.85], to: [1.45, 6.55], thickness: 0.1, height: 2.0, texture: wall_gravel}        # room B west wall
  - {from: [7.45, 4.35], to: [8.05, 4.35], thickness: 0.1, height: 2.0, texture: wall_rich}          # room B: textured partition seen through the doorway
posters:
  - {x: 0.0, y: 0.9, theta: 0.0, width: 1.2, height: 1.2, z: 0.1, texture: astronaut}       # start wall, facing +x
  - {x: 4.2, y: 0.0, theta: 1.5708, width: 1.6, height: 1.1, z: 0.1, texture: poster_7}     # THE poster, south wall, facing +y
  - {x: 6.1, y: 0.0, theta: 1.5708, width: 0.9, height: 0.7, z: 0.1, texture: coffee}       # a small picture before the doorway
  - {x: 2.6, y: 1.8, theta: -1.5708, width: 1.2, height: 0.9, z: 0.1, texture: poster_2}     # corridor north wall, facing -y
  - {x: 5.6, y: 1.8, theta: -1.5708, width: 1.2, height: 0.9, z: 0.1, texture: chelsea}
  - {x: 4.0, y: 6.5, theta: -1.5708, width: 1.4, height: 1.0, z: 0.1, texture: coffee}       # room B north wall, facing -y
  - {x: 6.5, y: 6.5, theta: -1.5708, width: 1.4, height: 1.0, z: 0.1, texture: rocket}
  - {x: 1.5, y: 4.0, theta: 0.0, width: 1.4, height: 1.0, z: 0.1, texture: chelsea}          # room B west wall, facing +x
robot:
  start: {x: 0.8, y: 0.9, theta: 0.0}
goals:
  goal: {x: 2.92, y: 5.45, theta: 3.1416}
waypoints:
  # the feature-aware drive (replay.world_check, make bench-vslam): turn counter-clockwise towards the
  # textured north wall, back along the corridor to below the doorway, turn clockwise looking at the
  # corridor's north wall, through the doorway towards room B's textured partition, then left to the goal.
  detour: [[0.8, 0.9, 0.0], [0.8, 0.9, 1.5708], [0.8, 0.9, 3.1416], [7.75, 0.9, 3.1416], [7.75, 0.9, 1.5708],
           [7.75, 3.3, 1.5708], [7.75, 3.3, 2.7230], [2.92, 5.45, 2.7230]]
