"""Building blocks shared by the scenario's table schemas (the scenario itself, its excitations).

A leaf module (pydantic only), so every schema module can import it without a cycle.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    """A scenario table: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid")


class KeyedError(ValueError):
    """A validator's complaint about ``key`` (dotted, relative to the model that raises it).

    ``related`` lists other keys (absolute) whose ``--set`` may have caused it.
    """

    def __init__(self, key: str, message: str, related: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.key = key
        self.message = message
        self.related = related
