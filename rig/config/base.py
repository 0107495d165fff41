"""The base of every config section: strict types, finite numbers, unknown keys refused, immutable.

Strict means no coercion: "1000" is not a number, `true` is not 1, 2.5 is not an int. An int is taken
where a float is asked for (1000 is 1000.0). No float may be NaN or infinite: a key that can be "off"
says so with null (`frozen_cycles: null`, `until: null`), never with .inf. YAML sequences arrive as
tuples (`as_tuples`): every section is immutable, and strict mode would refuse a list for a tuple.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict


class Section(BaseModel):
    """A config section. Unknown keys are rejected; a loaded config cannot be changed by accident."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, strict=True, allow_inf_nan=False, validate_default=True, defer_build=True
    )


def as_tuples(data: Any) -> Any:
    """A parsed YAML document with every list turned into a tuple (the schema's sequences are tuples)."""
    if isinstance(data, dict):
        return {k: as_tuples(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return tuple(as_tuples(v) for v in data)
    return data


def one_of(*values: int) -> Any:
    """An int (strictly: not a bool, not 2.0) that must be one of `values`; Literal[1, -1] takes True."""

    def check(v: int) -> int:
        if v not in values:
            raise ValueError(f"must be one of {', '.join(map(str, values))}, got {v}")
        return v

    return Annotated[int, AfterValidator(check)]
