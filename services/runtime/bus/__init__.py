"""Typed bus: one interface, two implementations (Zenoh, in-process)."""

from runtime.bus.base import Bus, BusClosed, Publisher, QueryError, QueryTimeout, Role, Subscription
from runtime.bus.inproc import Hub, InProcBus
from runtime.keys import Qos, RegistryError

__all__ = [
    "Bus", "BusClosed", "Publisher", "QueryError", "QueryTimeout", "Role", "Subscription", "Hub", "InProcBus",
    "Qos", "RegistryError", "open_bus",
]

_PROCESS_HUB = Hub()


def open_bus(service: str, settings, role: Role = Role.SERVICE, log=None) -> Bus:
    """Open the bus the settings name (`settings` is a runtime.settings.BusSettings)."""
    if settings.mode == "inproc":
        return InProcBus(service, _PROCESS_HUB, role, log)
    import zenoh

    from runtime.bus.zenoh_bus import ZenohBus, zenoh_config

    base = zenoh.Config.from_file(str(settings.zenoh_config)) if settings.zenoh_config else None
    conf = zenoh_config(settings.mode, settings.listen, settings.connect, settings.multicast_scouting, base=base)
    return ZenohBus(service, conf, role, log)
