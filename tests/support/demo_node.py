"""A small node for bus tests, run on the in-process bus and as a Zenoh subprocess.

Plays the mapper: counts tracking messages (reliable queue), republishes a frontier
cluster per message, serves grid snapshots whose version is the count, and reports
degraded health while tracking is lost.
"""

from __future__ import annotations

import sys

from runtime.bus import Qos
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
        self.frontiers = self.bus.publisher("robot/map/frontiers", map.FrontierClusters)
        self.bus.subscribe("robot/vslam/tracking", slam.TrackingState, self.on_tracking, qos=Qos.RELIABLE)
        self.bus.queryable("robot/map/grid/snapshot", common.SnapshotRequest, map.OccupancyGrid, self.on_snapshot)

    def on_tracking(self, msg: slam.TrackingState) -> None:
        self.count += 1
        out = map.FrontierClusters(header=self.header("map"), grid_version=self.count)
        out.clusters.add(id=msg.associated_map_points * self.settings.echo_scale)
        self.frontiers.put(out)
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
        return {"tracking_messages": self.count}


if __name__ == "__main__":
    sys.exit(run_service(DemoNode, DemoSettings))
