"""A small node for bus tests, run on the in-process bus and as a Zenoh subprocess.

Plays the mapper: takes map-point deltas (a reliable key: every one arrives, in order) and
answers each with a grid whose version counts them and whose map id echoes the delta's; serves
grid snapshots; reports degraded health while the latest tracking state (a latest-wins key) is LOST.
"""

from __future__ import annotations

import sys

from runtime.msgs import common, map, slam, system
from runtime.node import Node, run_service
from runtime.settings import ServiceSettings


class DemoSettings(ServiceSettings):
    service: str = "mapper"
    echo_scale: int = 1


class DemoNode(Node):
    name = "mapper"

    def setup(self) -> None:
        self.count = 0
        self.grid = self.bus.publisher("robot/map/grid", map.OccupancyGrid)
        self.bus.subscribe("robot/vslam/map_points", slam.MapPoints, self.on_points)
        self.bus.subscribe("robot/vslam/tracking", slam.TrackingState, self.on_tracking)
        self.bus.queryable("robot/map/grid/snapshot", common.SnapshotRequest, map.OccupancyGrid, self.on_snapshot)

    def on_points(self, msg: slam.MapPoints) -> None:
        self.count += 1
        out = map.OccupancyGrid(header=self.header("map"), resolution=0.05)
        out.version.map_id = msg.version.map_id
        out.version.version = msg.version.version * self.settings.echo_scale
        self.grid.put(out)

    def on_tracking(self, msg: slam.TrackingState) -> None:
        if msg.state == slam.TRACKING_STATE_LOST:
            self.set_health(system.SERVICE_DEGRADED, "tracking lost")
        else:
            self.set_health(system.SERVICE_OK)

    def on_snapshot(self, req: common.SnapshotRequest) -> map.OccupancyGrid:
        if req.map_id == "boom":
            raise ValueError("no such map")
        g = map.OccupancyGrid(header=self.header("map"), resolution=0.05)
        g.version.map_id, g.version.version, g.version.full_snapshot = req.map_id, self.count, True
        return g

    def counters(self) -> dict[str, int]:
        return {"map_point_messages": self.count}


if __name__ == "__main__":
    sys.exit(run_service(DemoNode, DemoSettings))
