# A service on a second machine joins the stack through the robot's published router port: Zenoh is the
# distributed layer, so no code changes, only the endpoint. On the second machine (same image, `make images`
# or `docker load`), pointing at the robot:
#   ROBOT_ROUTER=tcp/nuc.local:7447 docker compose -f deploy/compose.second-host.yml -p second up -d planner
# The default endpoint, the Docker host's published port, is what `make compose-test` uses: a second project on
# its own network that reaches the first only through that port.

x-remote: &remote
  image: ${ROBOT_IMAGE:-robotstack}:${ROBOT_TAG:-latest}
  restart: unless-stopped
  stop_grace_period: 10s
  extra_hosts: ["host.docker.internal:host-gateway"]  # the Docker host, for the default endpoint
  healthcheck:
    test: [CMD, python, -m, runtime.healthcheck]
    interval: ${ROBOT_HEALTH_INTERVAL:-10s}
    timeout: 10s
    retries: 3
    start_period: 120s
  logging:
    driver: json-file
    options: {max-size: 10m, max-file: "3"}

x-env: &env
  ROBOT_BUS__MODE: client
  ROBOT_BUS__CONNECT: '["${ROBOT_ROUTER:-tcp/host.docker.internal:7447}"]'
  ROBOT_BUS__LISTEN: "[]"
  ROBOT_CLOCK: ${ROBOT_CLOCK:-bus}  # as on the robot: bus with the simulator, wall on a real robot
  ROBOT_LOG_FORMAT: ${ROBOT_LOG_FORMAT:-text}

services:
  # planning on a bigger machine: the robot's executive sends its plan requests (robot/planner/plan) here
  # (stop the robot's own planner first: `docker compose stop planner`; one server per queryable)
  planner:
    <<: *remote
    command: [python, -m, planner]
    environment: {<<: *env, ROBOT_SERVICE: planner}

  # camera processing off the robot: takes the robot's raw frames (here the simulator's) and publishes
  # robot/camera/rgbd back to it (stop the robot's own camera ingest first: one publisher per key)
  camera_ingest:
    <<: *remote
    command: [python, -m, camera_ingest]
    environment: {<<: *env, ROBOT_SERVICE: camera_ingest, ROBOT_DRIVER: replay, ROBOT_DOWNSAMPLE: "2"}
