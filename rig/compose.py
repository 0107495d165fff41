"""Configs that compose: a config may start from `base: FILE` and say only what differs.

`base` is a path relative to the file that names it (or absolute); the base may have a base of its own,
up to MAX_CHAIN files, and a chain that comes back to a file already in it is refused. The files merge key
by key, the later (nearer) file winning: mappings merge, anything else (a list, a number, null) replaces
the base's value whole, so `joints: [...]` states every joint. Every file of the chain is read by the
shared reader (rig.yamlfile) and its rules, and the origin of every key path is kept, so an error names
the file a wrong value came from.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rig.errors import RigError
from rig.yamlfile import read_yaml, shown

MAX_CHAIN = 16  # files in one chain of bases; far beyond any use, and a bound on the reading


@dataclass
class Composed:
    """The merged mapping of a chain of configs, and which file set each key path."""

    data: dict[str, Any]
    files: tuple[Path, ...]  # the file named first, then its base, its base's base ...
    origin: dict[tuple[str, ...], Path] = field(default_factory=dict)

    @property
    def source(self) -> str:
        """The name errors start with: the file, and its bases when it has any."""
        top = str(self.files[0])
        return top if len(self.files) == 1 else f"{top} (on {' <- '.join(map(str, self.files[1:]))})"

    def file_of(self, path: Sequence[str]) -> Path | None:
        """The file that set the value at `path` (a key path of strings), or None for a default."""
        key = tuple(str(p) for p in path)
        while key:
            if key in self.origin:
                return self.origin[key]
            key = key[:-1]
        return None


def compose(path: str | Path, what: str, error: type[RigError]) -> Composed:
    """Read `path` and its chain of bases into one mapping; `error` naming the file and key otherwise."""
    chain: list[Path] = []
    docs: list[dict[str, Any]] = []
    p = Path(path)
    while True:
        if p.resolve() in [c.resolve() for c in chain]:
            loop = " -> ".join(map(str, [*chain, p]))
            raise error(f"{chain[-1]}: base: {loop} comes back to a file already in the chain")
        if len(chain) == MAX_CHAIN:
            raise error(f"{chain[0]}: base: more than {MAX_CHAIN} files in the chain of bases")
        data = read_yaml(p, what, error)
        if not isinstance(data, dict):
            raise error(f"{p}: expected a mapping at the top level, got {type(data).__name__}")
        chain.append(p)
        docs.append(data)
        if "base" not in data:
            break
        base = data["base"]
        if not isinstance(base, str) or not base.strip():
            raise error(f"{p}: base: expected the path of a {what} file, got {shown(base)}")
        p = Path(base) if Path(base).is_absolute() else p.parent / base
    out = Composed({}, tuple(chain))
    for file, doc in zip(reversed(chain), reversed(docs), strict=True):
        out.data = _merge(out.data, {k: v for k, v in doc.items() if k != "base"}, (), file, out.origin)
    return out


def _merge(base: Any, over: Any, path: tuple[str, ...], file: Path,
           origin: dict[tuple[str, ...], Path]) -> Any:
    """`over` on top of `base`: mappings key by key, anything else whole; origin records who set what."""
    if isinstance(base, dict) and isinstance(over, dict):
        merged = dict(base)
        for key, value in over.items():
            merged[key] = _merge(base.get(key), value, (*path, str(key)), file, origin)
        return merged
    for key in [k for k in origin if k[: len(path)] == path]:  # replaced whole: its old parts are gone
        del origin[key]
    _record(over, path, file, origin)
    return over


def _record(value: Any, path: tuple[str, ...], file: Path, origin: dict[tuple[str, ...], Path]) -> None:
    origin[path] = file
    if isinstance(value, dict):
        for key, v in value.items():
            _record(v, (*path, str(key)), file, origin)
