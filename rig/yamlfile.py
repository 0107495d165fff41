"""Reading the project's YAML files (config, load plans, calibrations) with one kind of error message.

A file is read by one reader with bounds, so that no file can turn into a traceback or exhaust memory:
at most MAX_BYTES (a config is ~6 KB; /dev/zero stops there), UTF-8 only (a Latin-1 or binary file is
named as such), nesting at most MAX_DEPTH deep (100 000 brackets would overflow Python's stack), and
aliases expanding to at most MAX_NODES nodes (a billion-laughs bomb of a kilobyte is refused before it is
built). Values quoted in messages are cut at MAX_SHOWN characters.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rig.errors import RigError

MAX_BYTES = 1 << 20
MAX_DEPTH = 64
MAX_NODES = 100_000
MAX_SHOWN = 80


class _Refused(yaml.YAMLError):
    """A document beyond the reader's bounds (too deep, aliases expanding too far)."""


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader counting depth and the nodes aliases stand for while it composes."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0
        self._sizes: dict[int, int] = {}

    def _size(self, node: yaml.Node) -> int:
        """Nodes under `node` counted as if every alias were a copy (memoized: shared nodes count once)."""
        key = id(node)
        if key not in self._sizes:
            if isinstance(node, yaml.SequenceNode):
                size = 1 + sum(self._size(v) for v in node.value)
            elif isinstance(node, yaml.MappingNode):
                size = 1 + sum(self._size(k) + self._size(v) for k, v in node.value)
            else:
                size = 1
            self._sizes[key] = size
        return self._sizes[key]

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            node = super().compose_node(parent, index)
            self._count(self._size(node) if node is not None else 1)
            return node
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _Refused(f"nested more than {MAX_DEPTH} levels deep (line {mark.line + 1})")
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._count(1)
        return node

    def _count(self, n: int) -> None:
        self._nodes += n
        if self._nodes > MAX_NODES:
            raise _Refused(f"expands to more than {MAX_NODES} nodes (aliases repeat what they name)")


# YAML 1.1 (PyYAML) reads 1e5 and 1.0e5 as strings: only 1.0e+5 is a float there. A config written by a
# person says 1.0e5 and means the number, as YAML 1.2 does; the strict schema would refuse the string.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_BoundedLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789"))


def parse_yaml(text: str) -> Any:
    """The document in `text`, within the bounds; yaml.YAMLError otherwise."""
    loader = _BoundedLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def read_yaml(path: str | Path, what: str, error: type[RigError]) -> Any:
    """The parsed document; a missing, oversized, non-UTF-8 or bad YAML file is `error` naming the file."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(raw) > MAX_BYTES:
        raise error(f"{p}: {what} is larger than {MAX_BYTES // 1024} KiB: not a {what} file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = f"byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        raise error(f"{p}: {what} is not UTF-8 text ({bad})") from None
    if "\x00" in text:
        raise error(f"{p}: {what} is not text (a NUL byte at offset {text.index(chr(0))})")
    try:
        return parse_yaml(text)
    except _Refused as exc:
        raise error(f"{p}: {what} refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise error(f"{p}: not valid YAML: {shorten(str(exc), 400)}") from None


def shorten(text: str, limit: int = MAX_SHOWN) -> str:
    """`text` cut to `limit` characters, saying how much was left out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"


def shown(value: Any) -> str:
    """A value as an error message quotes it: repr, a mapping as {...}, at most MAX_SHOWN characters."""
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, list | tuple) and len(value) > 16:  # repr of a huge sequence is itself the cost
        return f"[{len(value)} items]"
    return shorten(repr(value))


def format_validation_error(
    source: str, exc: ValidationError, title: str = "invalid config",
    where: Callable[[list[str]], list[str]] | None = None,
) -> str:
    """Every problem pydantic found, one line each: key path, what is wrong, the value given.

    `where` may rewrite a key path (e.g. number a plan's steps from 1).
    """
    count = exc.error_count()
    lines = [f"{source}: {title} ({count} problem{'s' if count > 1 else ''})"]
    for err in exc.errors()[:20]:  # the first 20; a file wrong everywhere needs no longer message
        loc = [str(p) for p in err["loc"] if not str(p).startswith(("function-", "tuple["))]
        if where is not None:
            loc = where(loc)
        key = shorten(".".join(loc) or "(top level)")
        if err["type"] == "extra_forbidden":
            lines.append(f"  {key}: unknown key")
            continue
        msg = shorten(err["msg"].removeprefix("Value error, "), 300)
        lines.append(f"  {key}: {msg} (got {shown(err.get('input'))})")
    if count > 20:
        lines.append(f"  ... and {count - 20} more")
    return "\n".join(lines)
