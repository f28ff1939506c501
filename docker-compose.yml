# The stack in containers: `docker compose up -d` (Compose v2) or `docker-compose up -d` (1.29); see docs/deploy.md.
#   profile sim   (the default, from .env): the replay service stands in for the camera and the Arduino, and
#                 every service follows the simulator's clock
#   profile robot (on the NUC: `docker compose --env-file deploy/robot.env up -d`): camera ingest on the USB
#                 camera, the motor bridge on the Arduino's serial device, no replay, the wall clock
# One image for every Python service (deploy/docker/Dockerfile, `make images`), each service a different command.
# Every service is a client of the Zenoh router (the only bus port published, for a second machine to join),
# has a health check that asks the bus for its liveliness token and health status (runtime.healthcheck: fails
# unless the service reports ok), restarts unless stopped, starts once what it needs is healthy, runs as the
# image's non-root user and logs to the container's output.
#
# Adding a service: a few lines, e.g.
#   planner:
#     <<: *service
#     command: [python, -m, planner]
#     environment: {<<: *env, ROBOT_SERVICE: planner}
# (and `profiles: [sim]` or `[robot]` if it runs in one of them only; `volumes:` for what it keeps).
#
# CPU priority: `cpu_shares` (the cgroup's cpu.shares / cpu.weight) is the kernel's weight of the service's
# `nice` in deploy/stack.yaml (runtime/priority.py cpu_weight: 1024 at nice 0, 335 at 5, 110 at 10): the safety
# path (router, motor bridge, gateway, executive) at 1024, the heavy compute below it, so that a busy VSLAM or
# mapper cannot keep the e-stop waiting for a CPU. Shares only matter when the cores are all busy.

x-env: &env
  ROBOT_BUS__MODE: client
  ROBOT_BUS__CONNECT: '["tcp/router:7447"]'
  ROBOT_BUS__LISTEN: "[]"
  ROBOT_CLOCK: ${ROBOT_CLOCK:-bus}  # bus: the simulator's clock (.env); wall on the robot (deploy/robot.env)
  ROBOT_LOG_FORMAT: ${ROBOT_LOG_FORMAT:-text}
  ROBOT_LOG_LEVEL: ${ROBOT_LOG_LEVEL:-INFO}

x-service: &service
  image: ${ROBOT_IMAGE:-robotstack}:${ROBOT_TAG:-latest}
  restart: unless-stopped
  stop_grace_period: 10s
  healthcheck:
    test: [CMD, python, -m, runtime.healthcheck]
    interval: ${ROBOT_HEALTH_INTERVAL:-10s}
    timeout: 10s
    retries: 3
    start_period: 120s
  logging:
    driver: json-file
    options: {max-size: 10m, max-file: "3"}
  depends_on:
    router: {condition: service_healthy}

services:
  router:
    <<: *service
    cpu_shares: 1024
    command: [python, -m, router]
    environment:
      ROBOT_SERVICE: router
      ROBOT_BUS__MODE: router
      ROBOT_BUS__LISTEN: '["tcp/0.0.0.0:7447"]'
      ROBOT_BUS__ZENOH_CONFIG: /opt/robotstack/deploy/zenoh/router.json5
    ports: ["${ROBOT_ROUTER_PUBLISH:-7447}:7447"]
    depends_on: {}

  # ---- in both profiles ----------------------------------------------------------------------------------------
  executive:
    <<: *service
    cpu_shares: 1024
    command: [python, -m, executive]
    environment: {<<: *env, ROBOT_SERVICE: executive, ROBOT_STATE_DIR: /var/lib/robot/missions}
    volumes: ["missions:/var/lib/robot/missions"]  # the mission queue, kept across restarts and upgrades

  gateway:
    <<: *service
    cpu_shares: 1024
    command: [python, -m, gateway]
    environment:
      <<: *env
      ROBOT_SERVICE: gateway
      ROBOT_HOST: 0.0.0.0
      ROBOT_PORT: "8080"
      ROBOT_DB_PATH: /var/lib/robot/gateway/gateway.sqlite
      # ROBOT_API_TOKEN from the environment, else the token file on the volume (made at first start:
      # `docker compose exec gateway cat /var/lib/robot/gateway/api-token`)
      ROBOT_API_TOKEN: ${ROBOT_API_TOKEN:-}
      ROBOT_API_TOKEN_FILE: /var/lib/robot/gateway/api-token
    ports: ["${ROBOT_GATEWAY_PUBLISH:-127.0.0.1:8080}:8080"]  # the REST API (loopback unless told otherwise)
    volumes: ["gateway:/var/lib/robot/gateway"]  # goals and requests (SQLite), the token

  vslam:
    <<: *service
    cpu_shares: 110
    command: [python, -m, vslam]
    environment: {<<: *env, ROBOT_SERVICE: vslam, ROBOT_WIDTH: "320"}
    volumes: ["maps:/var/lib/robot/maps"]  # `robotctl vslam save /var/lib/robot/maps/NAME`; ROBOT_LOAD_MAP

  mapper:
    <<: *service
    cpu_shares: 110
    command: [python, -m, mapper]
    environment:
      <<: *env
      ROBOT_SERVICE: mapper
      ROBOT_POSE_SOURCE: vslam
      ROBOT_STATE_DIR: /var/lib/robot/maps/mapper  # autosave, reloaded after a restart (same VSLAM map)
    volumes: ["maps:/var/lib/robot/maps"]  # ROBOT_SEED_MAP=/var/lib/robot/maps/NAME.yaml starts from a saved map

  planner:
    <<: *service
    cpu_shares: 335
    command: [python, -m, planner]
    environment: {<<: *env, ROBOT_SERVICE: planner}

  vision:
    <<: *service
    cpu_shares: 110
    command: [python, -m, vision]
    environment: {<<: *env, ROBOT_SERVICE: vision, ROBOT_POSE_SOURCE: vslam}

  # ---- simulation (profile sim) ----------------------------------------------------------------------------------
  replay:
    <<: *service
    cpu_shares: 335
    profiles: [sim]
    command: [python, -m, replay]
    environment:
      <<: *env
      ROBOT_SERVICE: replay
      ROBOT_CLOCK: wall  # the simulator is the clock (robot/clock), paced by the wall clock
      ROBOT_WORLD: ${ROBOT_WORLD:-paper_env1}
      ROBOT_SERIAL_TCP: 0.0.0.0:5760  # the Arduino stand-in's line, for motor_bridge_sim (never published)
    expose: ["5760"]

  camera_ingest_sim:
    <<: *service
    cpu_shares: 110
    profiles: [sim]
    command: [python, -m, camera_ingest]
    environment: {<<: *env, ROBOT_SERVICE: camera_ingest, ROBOT_DRIVER: replay, ROBOT_DOWNSAMPLE: "2"}
    depends_on:
      router: {condition: service_healthy}
      replay: {condition: service_healthy}

  motor_bridge_sim:
    <<: *service
    cpu_shares: 1024
    profiles: [sim]
    command: [python, -m, motor_bridge]
    # ROBOT_ESTOP_LATCH: after a (re)start the wheels stay stopped until the gateway's e-stop state arrives
    environment: {<<: *env, ROBOT_SERVICE: motor_bridge, ROBOT_PORT: "socket://replay:5760", ROBOT_ESTOP_LATCH: "true"}
    depends_on:
      router: {condition: service_healthy}
      replay: {condition: service_healthy}

  # ---- the robot's hardware (profile robot; device names from the udev rules of docs/deploy.md) ----------------
  camera_ingest:
    <<: *service
    cpu_shares: 110
    profiles: [robot]
    command: [python, -m, camera_ingest]
    environment:
      <<: *env
      ROBOT_SERVICE: camera_ingest
      ROBOT_DRIVER: ${ROBOT_CAMERA_DRIVER:-openni2}
      ROBOT_DOWNSAMPLE: "2"  # 640x480 -> 320x240, what vslam takes
    # the camera is a USB device opened through libusb: the bus, hot-plug included (USB character major 189)
    volumes: ["/dev/bus/usb:/dev/bus/usb"]
    device_cgroup_rules: ["c 189:* rmw"]

  motor_bridge:
    <<: *service
    cpu_shares: 1024
    profiles: [robot]
    command: [python, -m, motor_bridge]
    environment: {<<: *env, ROBOT_SERVICE: motor_bridge, ROBOT_PORT: /dev/arduino, ROBOT_ESTOP_LATCH: "true"}
    devices: ["${ROBOT_ARDUINO:-/dev/arduino}:/dev/arduino"]

volumes:
  missions: {}  # executive: the mission queue
  maps: {}  # vslam's saved maps, the mapper's autosave and seed maps
  gateway: {}  # gateway: goals and requests (SQLite), the API token
