"""The base of every config section: strict (unknown keys are errors), immutable, no coercion surprises."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Section(BaseModel):
    """A config section. Unknown keys are rejected; a loaded config cannot be changed by accident."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True)
