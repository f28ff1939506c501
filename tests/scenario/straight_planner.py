"""A stand-in planner for tests of the scenario runner's frame: the straight turn-forward-turn motion to the goal,
checking nothing (no map, no feature constraint). Never used outside tests."""

from __future__ import annotations

import math

from runtime.msgs import planning
from runtime.node import Node
from runtime.settings import ServiceSettings


class StraightPlannerSettings(ServiceSettings):
    service: str = "planner"


class StraightPlanner(Node):
    name = "planner"

    def setup(self) -> None:
        self.requests = 0
        self.bus.queryable("robot/planner/plan", planning.PlanRequest, planning.PlanReply, self.plan)

    def plan(self, req: planning.PlanRequest) -> planning.PlanReply:
        self.requests += 1
        x0, y0, th0 = req.start.x, req.start.y, req.start.theta
        d = math.atan2(req.goal.y - y0, req.goal.x - x0)
        rep = planning.PlanReply(header=self.header("map"), id=req.id, error=planning.PLAN_OK)
        states = [(x0, y0, th0, planning.MOTION_START, 0.0),
                  (x0, y0, d, planning.MOTION_TURN, math.remainder(d - th0, 2 * math.pi)),
                  (req.goal.x, req.goal.y, d, planning.MOTION_FORWARD, 0.0)]
        if req.tolerance_theta < math.pi:
            states.append((req.goal.x, req.goal.y, req.goal.theta, planning.MOTION_TURN,
                           math.remainder(req.goal.theta - d, 2 * math.pi)))
        for x, y, th, m, turn in states:
            s = rep.path.states.add(motion=m, turn=turn, predicted_map_points=-1)
            s.pose.x, s.pose.y, s.pose.theta = x, y, th
        rep.path.reaches_goal = True
        rep.path.length = math.hypot(req.goal.x - x0, req.goal.y - y0)
        return rep
