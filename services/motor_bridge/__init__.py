"""Motor bridge: velocity commands to the motor board over a serial port; odometry, IR and IMU back."""
