# The report's maze (DD2425): 4 x 4 m, thin inner walls, 10 small objects of the report's kinds
# (cubes, balls, a cylinder, hollow shapes) in its 7 colours, several of them close to walls.
# Hollow objects are invisible to the depth camera (the report, Fig. 8a); balls are spheres.
name: maze
notes: >
  Walls 0.05 m thick and 0.4 m high (the camera at 0.29 m sees their tops in the distance);
  yellow floor as in the report. Corridors are at least 0.8 m wide.
bounds: [-0.2, -0.2, 4.2, 4.2]
textures:
  wood: {kind: noise, colour: [205, 175, 135], contrast: 0.22, scale: 0.03, seed: 5, tile: [1.0, 1.0]}
  board: {kind: noise, colour: [225, 225, 220], contrast: 0.12, scale: 0.05, seed: 6, tile: [1.0, 1.0]}
floor: {texture: floor_yellow}
lights:
  ambient: 0.6
  points:
    - {x: 1.0, y: 1.0, z: 2.5, intensity: 0.45, falloff: 3.0}
    - {x: 3.0, y: 1.0, z: 2.5, intensity: 0.45, falloff: 3.0}
    - {x: 1.0, y: 3.0, z: 2.5, intensity: 0.45, falloff: 3.0}
    - {x: 3.0, y: 3.0, z: 2.5, intensity: 0.45, falloff: 3.0}
walls:
  - {polygon: [[0, 0], [4, 0], [4, 4], [0, 4]], closed: true, thickness: 0.05, height: 0.4, texture: wood}
  - {from: [1.0, 0.0], to: [1.0, 2.4], thickness: 0.05, height: 0.4, texture: board}
  - {from: [2.0, 1.0], to: [2.0, 4.0], thickness: 0.05, height: 0.4, texture: wood}
  - {from: [2.0, 1.0], to: [2.9, 1.0], thickness: 0.05, height: 0.4, texture: board}
  - {from: [3.0, 0.0], to: [3.0, 0.5], thickness: 0.05, height: 0.4, texture: wood}
  - {from: [3.0, 2.0], to: [4.0, 2.0], thickness: 0.05, height: 0.4, texture: board}
  - {from: [2.0, 3.0], to: [3.1, 3.0], thickness: 0.05, height: 0.4, texture: board}
  - {from: [0.0, 3.2], to: [1.1, 3.2], thickness: 0.05, height: 0.4, texture: wood}
objects:
  - {id: red_cube, kind: cube, colour: red, size: 0.05, x: 0.5, y: 2.2, theta: 0.3}
  - {id: red_ball, kind: ball, colour: red, size: 0.045, x: 1.5, y: 0.1}          # against the south wall
  - {id: blue_cube, kind: cube, colour: blue, size: 0.05, x: 2.5, y: 1.5, theta: 0.7}
  - {id: green_cube, kind: cube, colour: green, size: 0.05, x: 3.9, y: 0.9}       # against the east wall
  - {id: yellow_cube, kind: cube, colour: yellow, size: 0.05, x: 1.5, y: 3.6, theta: 0.2}
  - {id: yellow_ball, kind: ball, colour: yellow, size: 0.045, x: 2.6, y: 3.5}
  - {id: light_green_cylinder, kind: cylinder, colour: light_green, size: 0.05, x: 0.1, y: 1.2}   # against the west wall
  - {id: blue_triangle, kind: triangle, colour: blue, size: 0.06, x: 3.5, y: 2.9, hollow: true}
  - {id: purple_cross, kind: cross, colour: purple, size: 0.06, x: 1.92, y: 2.0, hollow: true}   # against an inner wall
  - {id: patric, kind: star, colour: orange, size: 0.07, x: 3.4, y: 0.3, hollow: true}
robot:
  start: {x: 0.5, y: 0.5, theta: 1.5708}
goals:
  goal: {x: 3.5, y: 3.5, theta: 0.0}
  centre: {x: 1.5, y: 1.5}
waypoints:
  # up the west corridor and back: a short sequence for offline VSLAM tests
  west_corridor: [[0.5, 0.5, 1.5708], [0.5, 2.6, 1.5708], [0.5, 2.6, -1.5708], [0.5, 0.6, -1.5708]]
  # a closed drive of 10.5 m through the corridors, back to the start (make bench-vslam): up the west
  # corridor, east over the end of the x = 1 wall, down the middle corridor, turn round looking east under the
  # end of the x = 2 wall, and the same way back (the maze has no cycle: every inner wall hangs on the outer one).
  # It starts 0.1 m north of the robot's start and never stops the camera closer than 0.5 m to the wall it faces:
  # at the turns of an earlier loop (0.3-0.4 m) the wall filled the view inside or at the edge of the depth
  # camera's 0.35 m minimum range, a few features and no depth, where no RGB-D SLAM tracks; and it never drives
  # facing the low-contrast `board` wall at x = 1 from across the middle corridor (24-50 ORB features).
  loop: [[0.5, 0.6, 1.5708], [0.5, 2.6, 1.5708], [0.5, 2.6, 0.2187], [1.4, 2.8, 0.2187], [1.4, 2.8, -1.5708],
         [1.4, 0.6, -1.5708], [1.4, 0.6, 0.0], [1.6, 0.6, 0.0], [1.6, 0.6, 1.5708], [1.6, 2.8, 1.5708],
         [1.6, 2.8, 3.339], [0.6, 2.6, -2.9442], [0.6, 2.6, -1.6208], [0.5, 0.6, -1.6208]]
