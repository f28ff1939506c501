"""Run the Zenoh router: `python -m router` (listen endpoint from ROBOT_BUS__LISTEN)."""

import sys

from pydantic import Field
from pydantic_settings import SettingsConfigDict

from runtime.node import Node, run_service
from runtime.settings import BusSettings, ServiceSettings


class RouterNode(Node):
    name = "router"

    def setup(self) -> None:
        self.log.info("routing on %s", ", ".join(self.settings.bus.listen))


class RouterSettings(ServiceSettings):
    model_config = SettingsConfigDict(env_prefix="ROBOT_", env_nested_delimiter="__", extra="forbid")
    service: str = "router"
    bus: BusSettings = Field(
        default_factory=lambda: BusSettings(mode="router", listen=["tcp/127.0.0.1:7447"], connect=[])
    )


if __name__ == "__main__":
    sys.exit(run_service(RouterNode, RouterSettings))
