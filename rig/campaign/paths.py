"""Config key paths (`plant.mass_factors[0]`, `control.p`): parsing, reading and writing a config mapping.

A campaign names what it varies by key path into the plain mapping a config YAML holds. `[*]` stands for
every element of a list, so `plant.mass_factors[*]` is three parameters, one per joint.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from rig.errors import RigError

Path = tuple[str | int, ...]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)?((?:\[(?:\d+|\*)\])*)")
_INDEX = re.compile(r"\[(\d+|\*)\]")


class PathError(RigError):
    """A key path that names nothing in the config."""


def parse(path: str) -> tuple[str | int, ...]:
    """`a.b[2].c` (or `a.b.2.c`) into ('a', 'b', 2, 'c'); '*' stays a string for expand()."""
    out: list[str | int] = []
    for part in str(path).strip().split("."):
        if part.isdigit() or part == "*":
            out.append("*" if part == "*" else int(part))
            continue
        m = _PART.fullmatch(part)
        if not m or not (m.group(1) or m.group(2)):
            raise PathError(f"{path!r} is not a key path (expected names joined by '.', indices as [n])")
        if m.group(1):
            out.append(m.group(1))
        out += ["*" if i == "*" else int(i) for i in _INDEX.findall(m.group(2))]
    if not out or not isinstance(out[0], str) or out[0] == "*":
        raise PathError(f"{path!r} is not a key path (it must start with a name)")
    return tuple(out)


def show(path: Path) -> str:
    """The canonical spelling: names by '.', indices in brackets."""
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


def _walk(data: Any, path: Path) -> Any:
    node = data
    for depth, key in enumerate(path):
        where = show(path[:depth]) or "the top level"
        if isinstance(key, int):
            if not isinstance(node, list):
                raise PathError(f"{show(path)}: {where} is not a list, it has no index [{key}]")
            if not 0 <= key < len(node):
                raise PathError(f"{show(path)}: index [{key}] out of range ({where} has {len(node)} entries)")
            node = node[key]
        else:
            if not isinstance(node, dict):
                raise PathError(f"{show(path)}: {where} is not a section, it has no key {key!r}")
            if key not in node:
                known = ", ".join(sorted(node)) if len(node) < 25 else f"{len(node)} keys"
                raise PathError(f"{show(path)}: unknown key path ({where} has no key {key!r}; "
                                f"it has {known})")
            node = node[key]
    return node


def get(data: Any, path: Path) -> Any:
    """The value at path; PathError naming the first step that does not exist."""
    return _walk(data, path)


def expand(data: Any, path: tuple[str | int, ...]) -> list[Path]:
    """Every concrete path a pattern names ('*' at each list element), each checked to exist."""
    if "*" not in path:
        _walk(data, path)
        return [path]
    i = path.index("*")
    head = path[:i]
    node = _walk(data, head)
    if not isinstance(node, list):
        raise PathError(f"{show(head)}[*]: {show(head)} is not a list")
    out: list[Path] = []
    for k in range(len(node)):
        out += expand(data, (*head, k, *path[i + 1:]))
    return out


def with_values(data: dict, values: dict[Path, Any]) -> dict:
    """A deep copy of data with each path set to its value."""
    out = copy.deepcopy(data)
    for path, value in values.items():
        parent = _walk(out, path[:-1])
        parent[path[-1]] = value
    return out
