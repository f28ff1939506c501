"""Run the planner service: `python -m planner` (queryables robot/planner/plan, route, tsp)."""

import sys

from planner.node import PlannerNode, PlannerSettings
from runtime.node import run_service

if __name__ == "__main__":
    sys.exit(run_service(PlannerNode, PlannerSettings))
