# The stack: the one list of services `robotctl run` (make run) starts as local processes,
# after the Zenoh router. Each entry runs `python -m MODULE ARGS...` with ROBOT_SERVICE=name,
# ROBOT_BUS__CONNECT pointing at the router, plus `env`. Later issues add their services.
router:
  port: 7447
services: []
