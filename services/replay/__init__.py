"""Simulator and log player standing in for the hardware (issue 3): pure cores for world, camera, route."""
