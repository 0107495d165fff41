"""Reading the project's YAML files (config, load plans, calibrations) with one kind of error message."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rig.errors import RigError


def read_yaml(path: str | Path, what: str, error: type[RigError]) -> Any:
    """The parsed document; a missing file or bad YAML is `error` naming the file (and `what` it is)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{p}: not valid YAML: {exc}") from None


def format_validation_error(
    source: str, exc: ValidationError, title: str = "invalid config",
    where: Callable[[list[str]], list[str]] | None = None,
) -> str:
    """Every problem pydantic found, one line each: key path, what is wrong, the value given.

    `where` may rewrite a key path (e.g. number a plan's steps from 1).
    """
    count = exc.error_count()
    lines = [f"{source}: {title} ({count} problem{'s' if count > 1 else ''})"]
    for err in exc.errors():
        loc = [str(p) for p in err["loc"] if not str(p).startswith(("function-", "tuple["))]
        if where is not None:
            loc = where(loc)
        key = ".".join(loc) or "(top level)"
        if err["type"] == "extra_forbidden":
            lines.append(f"  {key}: unknown key")
            continue
        value = err.get("input")
        shown = repr(value) if not isinstance(value, dict) else "{...}"
        lines.append(f"  {key}: {err['msg'].removeprefix('Value error, ')} (got {shown})")
    return "\n".join(lines)
