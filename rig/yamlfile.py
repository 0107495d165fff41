"""Reading the project's YAML files (configs, calibrations, load plans, specs): one reader, one set of rules.

A file is read by one reader with bounds, so that no file can turn into a traceback, a hang or exhaust
memory: a regular file only (a FIFO would block the reader, a device never end; neither is opened), at most
MAX_BYTES (a config is ~6 KB), UTF-8 only (a Latin-1 or binary file is named as such), nesting at most
MAX_DEPTH deep (100 000 brackets would overflow Python's stack), and aliases expanding to at most MAX_NODES
nodes (a billion-laughs bomb of a kilobyte is refused before it is built). Values quoted in messages are
cut at MAX_SHOWN characters.

A config is safety-relevant, so what YAML 1.1 (PyYAML) would read silently and surprisingly is refused,
naming the key path and the line (docs/config.md lists the rules): a key given twice (the last
would win), a key that is not text (1, null, yes: mixed key types cannot even be sorted), the merge key
`<<`, and scalars YAML 1.1 and 1.2 read differently: base-60 `16:40` (1000), `0x5`, `010` (8), `0b11`,
`1_000`, `yes`/`no`/`on`/`off` as booleans; and integers longer than MAX_INT_DIGITS digits (no value a file
here takes has more; Python refuses to read 4300).
"""

from __future__ import annotations

import os
import re
import stat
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


class Refused(yaml.YAMLError):
    """A document beyond the reader's bounds or against its rules; the message names the key path."""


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
                raise Refused(f"nested more than {MAX_DEPTH} levels deep (line {mark.line + 1})")
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._count(1)
        return node

    def _count(self, n: int) -> None:
        self._nodes += n
        if self._nodes > MAX_NODES:
            raise Refused(f"expands to more than {MAX_NODES} nodes (aliases repeat what they name)")


# YAML 1.1 (PyYAML) reads 1e5 and 1.0e5 as strings: only 1.0e+5 is a float there. A config written by a
# person says 1.0e5 and means the number, as YAML 1.2 does; the strict schema would refuse the string.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_BoundedLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789"))


_STR = "tag:yaml.org,2002:str"
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_BOOL = "tag:yaml.org,2002:bool"
_MERGE = "tag:yaml.org,2002:merge"
# What YAML 1.1 and the 1.2 core schema read alike; a scalar PyYAML resolves otherwise is refused.
_PLAIN_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")
_PLAIN_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?\Z"
                          r"|[-+]?\.(?:inf|Inf|INF)\Z|\.(?:nan|NaN|NAN)\Z")
_PLAIN_BOOL = {"true", "True", "TRUE", "false", "False", "FALSE"}
MAX_INT_DIGITS = 30  # the largest integer a file here takes is a seed below 2**64 (20 digits)


def _key_path(path: tuple[str, ...]) -> str:
    return ".".join(path) or "(top level)"


def _surprise(node: yaml.ScalarNode) -> str | None:
    """Why YAML 1.1 reads this scalar in a way a reader of the file would not expect, or None."""
    v = node.value
    if node.tag == _INT:
        digits = len(v.lstrip("+-"))
        if digits > MAX_INT_DIGITS:
            return f"an integer of {digits} digits: more than {MAX_INT_DIGITS} is beyond any value read here"
        if _PLAIN_INT.match(v):
            return None
        if ":" in v:
            return f"{v} is a base-60 number in YAML 1.1 (16:40 is 1000): quote it, or write the number"
        return (f"{v} is not a plain decimal integer: YAML 1.1 reads 0x/0b/leading-zero (octal)/1_000 "
                f"forms, YAML 1.2 reads them otherwise or not at all; write it in decimal")
    if node.tag == _FLOAT and not _PLAIN_FLOAT.match(v):
        if ":" in v:
            return f"{v} is a base-60 number in YAML 1.1: quote it, or write the number"
        return f"{v} is not a plain decimal number (YAML 1.1 reads 1_000.5 forms): write it without _"
    if node.tag == _BOOL and v not in _PLAIN_BOOL:
        return f"{v} is a boolean in YAML 1.1 and text in YAML 1.2: write true or false, or quote it"
    return None


def _check_node(node: yaml.Node, path: tuple[str, ...], seen: set[int]) -> None:
    """Every mapping's keys are distinct text, and no scalar is a YAML 1.1 surprise; Refused otherwise."""
    if id(node) in seen:  # an alias: checked where its anchor stands
        return
    seen.add(id(node))
    if isinstance(node, yaml.ScalarNode):
        why = _surprise(node)
        if why is not None:
            raise Refused(f"{_key_path(path)}: {why} (line {node.start_mark.line + 1})")
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_node(item, (*path, str(i)), seen)
    elif isinstance(node, yaml.MappingNode):
        lines: dict[str, int] = {}
        for key, value in node.value:
            line = key.start_mark.line + 1
            if key.tag == _MERGE:
                raise Refused(f"{_key_path(path)}: the merge key << (line {line}) is not read: write the "
                               "keys out, or start the file from another with base:")
            if not isinstance(key, yaml.ScalarNode) or key.tag != _STR:
                shown_key = key.value if isinstance(key, yaml.ScalarNode) else "a collection"
                kind = key.tag.rsplit(":", 1)[-1]
                raise Refused(f"{_key_path(path)}: key {shorten(str(shown_key))} (line {line}) is read as "
                               f"{kind}, not text: quote it")
            if key.value in lines:
                raise Refused(f"{_key_path((*path, key.value))}: key given twice (lines {lines[key.value]} "
                               f"and {line}); the second would silently replace the first")
            lines[key.value] = line
            _check_node(value, (*path, key.value), seen)


def parse_yaml(text: str) -> Any:
    """The document in `text`, within the bounds and the rules; yaml.YAMLError otherwise."""
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_node(node, (), set())
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR,
                       "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def read_bytes(path: str | Path, what: str, error: type[RigError], limit: int = MAX_BYTES) -> bytes:
    """A regular file's bytes, at most `limit`; anything else is `error` naming the file.

    A FIFO is refused without being opened (opening one for reading blocks until a writer comes), and a
    device (/dev/zero never ends) likewise. The open itself is non-blocking and checked again, so a file
    swapped for a FIFO between the two looks cannot hang the reader either.
    """
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"{p}: {what} is {_kind(mode)}, not a regular file")
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as f:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):
                raise error(f"{p}: {what} is {_kind(mode)}, not a regular file")
            raw = f.read(limit + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(raw) > limit:
        raise error(f"{p}: {what} is larger than {limit // 1024} KiB: not a {what} file")
    return raw


def read_text(path: str | Path, what: str, error: type[RigError]) -> str:
    """A regular file's UTF-8 text, within MAX_BYTES; anything else is `error` naming the file."""
    p = Path(path)
    raw = read_bytes(p, what, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = f"byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        raise error(f"{p}: {what} is not UTF-8 text ({bad})") from None
    if "\x00" in text:
        raise error(f"{p}: {what} is not text (a NUL byte at offset {text.index(chr(0))})")
    return text


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error as one line: a rule or a bound broken, else where the syntax broke."""
    if isinstance(exc, Refused):
        return str(exc)
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None)
    return f"not valid YAML{where}: {shorten(problem, 300)}" if problem else f"not valid YAML: " \
        f"{shorten(' '.join(str(exc).split()), 400)}"


def read_yaml(path: str | Path, what: str, error: type[RigError]) -> Any:
    """The parsed document; a missing, irregular, oversized, non-UTF-8 or bad YAML file is `error`."""
    p = Path(path)
    return parse_text(read_text(p, what, error), str(p), error)


def write_atomically(path: str | Path, text: str) -> None:
    """Write `text` so that a reader sees the file whole or not at all: a hidden temporary beside it, then
    a rename over it. OSError as it comes (the caller names what the file is)."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, p)


def parse_text(text: str, source: str, error: type[RigError]) -> Any:
    """parse_yaml with any problem as `error` naming `source`."""
    try:
        return parse_yaml(text)
    except yaml.YAMLError as exc:
        raise error(f"{source}: {yaml_problem(exc)}") from None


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


_LEADING_PATH = re.compile(r"([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*)[: ]")


def format_validation_error(
    source: str, exc: ValidationError, title: str = "invalid config",
    where: Callable[[list[str]], list[str]] | None = None,
    origin: Callable[[list[str]], str | None] | None = None,
) -> str:
    """Every problem pydantic found, one line each: key path, what is wrong, the value given.

    `where` may rewrite a key path (e.g. number a plan's steps from 1); `origin` may name the file a key
    path's value came from (a config on a base), which then starts its line. A check spanning sections
    reports at the top level with the key path leading its message: that path is looked up instead.
    """
    count = exc.error_count()
    lines = [f"{source}: {title} ({count} problem{'s' if count > 1 else ''})"]
    for err in exc.errors()[:20]:  # the first 20; a file wrong everywhere needs no longer message
        loc = [str(p) for p in err["loc"] if not str(p).startswith(("function-", "tuple["))]
        if where is not None:
            loc = where(loc)
        key = shorten(".".join(loc) or "(top level)")
        msg = shorten(err["msg"].removeprefix("Value error, "), 300)
        file = None
        if origin is not None:
            named = loc or ((m := _LEADING_PATH.match(msg)) and m.group(1).split(".")) or []
            file = origin(named) if named else None
        if err["type"] == "extra_forbidden":
            lines.append(f"  {file + ': ' if file else ''}{key}: unknown key")
        elif file and not loc:  # a check across sections: its message leads with the key path
            lines.append(f"  {file}: {msg}")
        else:
            lines.append(f"  {file + ': ' if file else ''}{key}: {msg} (got {shown(err.get('input'))})")
    if count > 20:
        lines.append(f"  ... and {count - 20} more")
    return "\n".join(lines)
