# The stack: the one list of services `robotctl run` (make run) starts as local processes,
# after the Zenoh router. Each entry runs `python -m MODULE ARGS...` with ROBOT_SERVICE=name,
# ROBOT_BUS__CONNECT pointing at the router, plus `env` (any setting: ROBOT_<FIELD>).
# In simulation every service follows the simulator's clock (ROBOT_CLOCK=bus).
router:
  port: 7447
services:
  - name: replay
    module: replay
    doc: simulator (world, physics, RGB-D camera, Arduino stand-in on a pty), ground truth on sim/**
    env: {ROBOT_WORLD: paper_env1}
  - name: camera_ingest
    module: camera_ingest
    doc: RGB-D device (here the simulator's hw/camera/raw) -> robot/camera/rgbd, robot/camera/info
    env: {ROBOT_DRIVER: replay, ROBOT_CLOCK: bus}
