"""Service settings: environment (ROBOT_*, nested with __) plus an optional YAML file.

Validated once at start-up; an error names the setting and where it came from, and the
service exits with code 2 instead of failing mid-mission.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from pydantic_settings import BaseSettings, PydanticBaseSettingsSource, SettingsConfigDict, YamlConfigSettingsSource

from runtime.robot import DEFAULT_ROBOT_YAML

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"


class BusSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")
    mode: Literal["peer", "client", "router", "inproc"] = "peer"
    # Peers listen on an ephemeral loopback port and connect to the router; gossip then
    # links peers directly. Compose uses client mode to the router service.
    listen: list[str] = Field(default_factory=lambda: ["tcp/127.0.0.1:0"])
    connect: list[str] = Field(default_factory=lambda: [DEFAULT_ROUTER])
    multicast_scouting: bool = False
    # Optional Zenoh JSON5 file the endpoints above are applied over (deploy/zenoh/*.json5).
    zenoh_config: Path | None = None

    @field_validator("listen", "connect")
    @classmethod
    def _endpoints(cls, v: list[str]) -> list[str]:
        for e in v:
            if "/" not in e:
                raise ValueError(f"endpoint {e!r} must look like tcp/HOST:PORT")
        return v


class ServiceSettings(BaseSettings):
    """Settings every service has. Subclass and add fields for a service's own parameters."""

    model_config = SettingsConfigDict(env_prefix="ROBOT_", env_nested_delimiter="__", extra="forbid")
    yaml_file_env: ClassVar[str] = "ROBOT_CONFIG"

    service: str = ""
    bus: BusSettings = Field(default_factory=BusSettings)
    robot_description: Path = DEFAULT_ROBOT_YAML
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    log_format: Literal["text", "json"] = "text"
    clock: Literal["wall", "bus"] = "wall"
    seed: int = 0
    health_period: float = Field(1.0, gt=0, description="seconds between health status messages")

    @classmethod
    def settings_customise_sources(cls, settings_cls, init_settings, env_settings, dotenv_settings,
                                   file_secret_settings) -> tuple[PydanticBaseSettingsSource, ...]:
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        path = os.environ.get(cls.yaml_file_env)
        if path:
            sources.append(_SectionYaml(settings_cls, Path(path)))
        return tuple(sources)


class _SectionYaml(YamlConfigSettingsSource):
    """A YAML config file: top-level keys, or a section named after the service."""

    def __init__(self, settings_cls, path: Path):
        if not path.is_file():
            raise SettingsError(f"config file {path} (from $ROBOT_CONFIG) does not exist")
        self._path = path
        super().__init__(settings_cls, yaml_file=path)

    def __call__(self) -> dict[str, Any]:
        data = super().__call__()
        service = self.settings_cls.model_fields["service"].default
        if service and isinstance(data.get(service), dict):
            common = {k: v for k, v in data.items() if not isinstance(v, dict) or k in self.settings_cls.model_fields}
            common.update(data[service])
            return common
        return data


class SettingsError(ValueError):
    """Invalid configuration: the message names each bad setting."""


def load_settings(cls: type[ServiceSettings], **overrides: Any) -> ServiceSettings:
    """Build `cls` from the environment, $ROBOT_CONFIG and overrides; SettingsError if invalid."""
    try:
        return cls(**overrides)
    except ValidationError as e:
        lines = [f"invalid settings for {cls.model_fields['service'].default or cls.__name__}:"]
        for err in e.errors():
            loc = ".".join(str(p) for p in err["loc"])
            env = "ROBOT_" + "__".join(str(p) for p in err["loc"]).upper()
            got = err.get("input")
            shown = "" if isinstance(got, dict) else f" (got {got!r})"
            lines.append(f"  {loc}: {err['msg']}{shown}  [env {env} or key {loc!r} in $ROBOT_CONFIG]")
        raise SettingsError("\n".join(lines)) from None
