"""Camera ingest: owns the RGB-D device and publishes processed frames on robot/camera/**."""
