# The one robot description (docs/interfaces.md). Every service reads the robot from here.
# SI units (m, rad, s) unless a name says otherwise. Frames: base_link is the robot
# centre on the floor, x forward, y left, z up; camera is the optical frame.
name: dd2425-maze-robot

drive:
  wheel_radius: 0.05          # m
  base_width: 0.20            # m, distance between the wheel contact points (B)
  ticks_per_rev: 360          # encoder ticks per wheel revolution (M)
  max_wheel_speed: 12.0       # rad/s at full PWM
  pwm_deadband_left: 45       # PWM added to a non-zero command (report section 4)
  pwm_deadband_right: 47
  pwm_max: 255

footprint:
  length: 0.23                # m, including wheels
  width: 0.23
  height: 0.29
  clearance: 0.05             # m kept free around the footprint when planning

limits:
  linear_velocity: 0.3        # m/s
  angular_velocity: 1.0       # rad/s
  linear_acceleration: 0.5    # m/s^2
  angular_acceleration: 2.0   # rad/s^2

camera:
  model: primesense-1.09
  width: 640
  height: 480
  fx: 525.0
  fy: 525.0
  cx: 319.5
  cy: 239.5
  depth_min: 0.35             # m
  depth_max: 4.5              # m
  depth_scale: 0.001          # m per depth unit on the bus (16-bit millimetres)
  rate: 30.0                  # Hz the device delivers
  # Optical frame on the base: 0.29 m high, pitched down so that the bottom image row
  # meets the floor 0.35 m ahead of the lens (atan(0.29/0.35) - atan(240/525) = 0.263 rad).
  pose_base:
    x: 0.08
    y: 0.0
    z: 0.29
    roll: 0.0
    pitch: 0.263              # rad, positive = looking down
    yaw: 0.0

ir_sensors:
  # GP2D120: 4-30 cm short range on the side pillars, for walls; GP2D12: 10-80 cm long
  # range at the centre, forward and backward. yaw is the beam direction in base_link.
  - {name: left_front,  model: GP2D120, x:  0.07, y:  0.10, z: 0.08, yaw:  1.5708, adc_channel: 0}
  - {name: left_rear,   model: GP2D120, x: -0.07, y:  0.10, z: 0.08, yaw:  1.5708, adc_channel: 1}
  - {name: right_front, model: GP2D120, x:  0.07, y: -0.10, z: 0.08, yaw: -1.5708, adc_channel: 2}
  - {name: right_rear,  model: GP2D120, x: -0.07, y: -0.10, z: 0.08, yaw: -1.5708, adc_channel: 3}
  - {name: front,       model: GP2D12,  x:  0.02, y:  0.00, z: 0.12, yaw:  0.0,    adc_channel: 4}
  - {name: rear,        model: GP2D12,  x: -0.02, y:  0.00, z: 0.12, yaw:  3.1416, adc_channel: 5}

imu:
  model: mpu6050
  x: 0.0
  y: 0.0
  z: 0.10
  rate: 50.0                  # Hz

serial:
  baud: 115200
  telemetry_rate: 50.0        # Hz, board to host
