"""python -m vision: the vision recognizer service (settings from ROBOT_*; ROBOT_MODEL names the model file)."""

import sys

from runtime.node import run_service
from vision.node import VisionNode, VisionSettings

sys.exit(run_service(VisionNode, VisionSettings))
