"""Valve controllers and their scenario configuration.

Each controller type has a config model (the ``[controller]`` table of a
scenario, discriminated by ``type``) and a class implementing
:class:`~twin.control.base.Controller`. Add a controller by adding both here.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field

from ..params import Frequency, Voltage
from .base import Controller
from .passive import ClosedValve, FixedVoltage


class _ControllerConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    rate: Frequency = Field(1000.0, gt=0, description="[Hz] sample rate; the physics rate must be a whole multiple")


class ClosedConfig(_ControllerConfig):
    """Valve shut for the whole run."""

    type: Literal["closed"] = "closed"

    def build(self) -> Controller:
        return ClosedValve(self.rate)


class FixedConfig(_ControllerConfig):
    """Valve held at ``voltage``."""

    type: Literal["fixed"]
    voltage: Voltage = Field(..., ge=0, le=10, description="[V] driver voltage, 0-10 V (opens at 4 V, full at 9 V)")

    def build(self) -> Controller:
        return FixedVoltage(self.rate, self.voltage)


ControllerConfig = Annotated[Union[ClosedConfig, FixedConfig], Field(discriminator="type")]

__all__ = ["Controller", "ControllerConfig", "ClosedConfig", "FixedConfig", "ClosedValve", "FixedVoltage"]
