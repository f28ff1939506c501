# The stack: the one list of services `robotctl run` (make run) starts as local processes,
# after the Zenoh router. Each entry runs `python -m MODULE ARGS...` with ROBOT_SERVICE=name,
# ROBOT_BUS__CONNECT pointing at the router, plus `env` (any setting: ROBOT_<FIELD>).
# In simulation every service follows the simulator's clock (ROBOT_CLOCK=bus).
#
# `nice` (default 0, -20..19) is a service's CPU priority, like `nice -n`: 0 for the safety and latency path
# (router, motor bridge, gateway, executive), higher for what may wait for a CPU (perception, mapping, the
# simulator). Each service runs in a session of its own, and with autogroup scheduling (Linux's default) the
# kernel shares the cores between sessions whatever a process's own nice says: so `robotctl run` sets both the
# service's autogroup nice (/proc/PID/autogroup) and its threads' nice, relative to its own. Raising needs no
# privilege; below 0 needs CAP_SYS_NICE. What cannot be applied is logged (`CPU priority not applied ...`), never
# fatal. docker-compose.yml gives the containers the same shares (cpu_shares = the kernel's weight of the nice
# value); docs/deploy.md ("CPU priority") has the figures.
router:
  port: 7447
  nice: 0
services:
  - name: replay
    module: replay
    nice: 5
    doc: simulator (world, physics, RGB-D camera, Arduino stand-in on a pty), ground truth on sim/**
    env: {ROBOT_WORLD: paper_env1}
  - name: camera_ingest
    module: camera_ingest
    nice: 10
    doc: RGB-D device (here the simulator's hw/camera/raw) -> robot/camera/rgbd, robot/camera/info
    env: {ROBOT_DRIVER: replay, ROBOT_CLOCK: bus, ROBOT_DOWNSAMPLE: "2"}
  - name: motor_bridge
    module: motor_bridge
    nice: 0  # the safety path: wheel commands and the e-stop
    doc: >
      cmd_vel / e-stop -> WHEEL_CMD on the serial port; board telemetry -> robot/drive/odom, ir, imu.
      ROBOT_PORT is the Arduino stand-in's pty link, a fixed path unique per user: replay's embedded
      stand-in makes /tmp/robotstack-$USER/arduino (or the standalone `standin` below). On the robot: /dev/ttyACM0.
      ROBOT_ESTOP_LATCH: after a (re)start the wheels stay stopped until the current e-stop state arrives (the
      gateway republishes it at 2 Hz; without the gateway, e.g. `--only standin,motor_bridge`, add it or set false).
    env: {ROBOT_PORT: "/tmp/robotstack-${USER}/arduino", ROBOT_CLOCK: bus, ROBOT_ESTOP_LATCH: "true"}
  - name: vslam
    module: vslam
    nice: 10
    doc: >
      RGB-D VSLAM at 320x240 (camera ingest downsamples the 640x480 device by 2): robot/camera/rgbd and
      robot/drive/odom (motion prior) -> robot/vslam/pose, robot/vslam/tracking, robot/vslam/map_points
      (versioned deltas, snapshot queryable); ROBOT_LOAD_MAP continues in a map saved by `robotctl vslam save`.
    env: {ROBOT_CLOCK: bus, ROBOT_WIDTH: "320"}
  - name: mapper
    module: mapper
    nice: 10
    doc: >
      depth + pose (robot/vslam/pose; ROBOT_POSE_SOURCE=odom maps on wheel odometry) + IR -> OctoMap ->
      robot/map/grid (layers occupancy, raw, thick, cost; versioned snapshots and deltas) and robot/map/frontiers
    env: {ROBOT_POSE_SOURCE: vslam, ROBOT_CLOCK: bus}
  - name: vision
    module: vision
    nice: 10
    doc: >
      robot/camera/rgbd -> objects by colour and shape (robot/vision/detections), tracked in map with the
      robot's pose from robot/vslam/pose (robot/vision/objects); debug image on robot/vision/debug.
    env: {ROBOT_CLOCK: bus}
  - name: standin
    module: replay.standin
    enabled: false
    doc: >
      Standalone Arduino stand-in (firmware core + physics, no camera) on the same link, for driving without
      the simulator: `robotctl run --only standin,motor_bridge`. Never together with replay's embedded one.
    args: [--world, paper_env1, --pty-link, "/tmp/robotstack-${USER}/arduino"]
  - name: executive
    module: executive
    nice: 0
    doc: >
      Mission executive: the mission queue (robot/mission/command, queue, state; status), kept in
      ROBOT_STATE_DIR across restarts (a restarted executive reports what it was doing and does not drive on).
    env: {ROBOT_CLOCK: bus, ROBOT_STATE_DIR: "/tmp/robotstack-${USER}/executive"}
  - name: planner
    module: planner
    nice: 5
    doc: >
      Planner: feature-constrained RRT* (OMPL) on robot/planner/plan, grid routes on robot/planner/route,
      visiting order on robot/planner/tsp; keeps robot/map/grid and robot/vslam/map_points (versioned,
      snapshot queries on a gap). ROBOT_MIN_MAP_POINTS is lambda (60), ROBOT_TIME_BUDGET the RRT* budget (1 s).
    env: {ROBOT_CLOCK: bus}
  - name: gateway
    module: gateway
    nice: 0  # e-stop and /status
    doc: >
      REST gateway (FastAPI on uvicorn, port ROBOT_PORT 8080): goals, status, map, e-stop, events under /api/v1,
      OpenAPI at /docs. Mirrors the executive's queue; goals and requests in SQLite (ROBOT_DB_PATH); republishes
      the latched e-stop at 2 Hz. Writes need ROBOT_API_TOKEN (`make run` generates one and prints it).
    env: {ROBOT_PORT: "8080", ROBOT_DB_PATH: "/tmp/robotstack-${USER}/gateway/gateway.sqlite"}
