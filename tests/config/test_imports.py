"""rig.config's modules import one another without a circle (issue 26 item 5): the section modules are
leaves, and what spans sections lives in rig.config.root. Read from the source (the module-level imports,
those under `if TYPE_CHECKING:` included: a circle for a type checker is a circle for a reader too), so
a circle is found whether or not Python would happen to resolve it at import time."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("rig", "firmware_protocol", "sim_backend")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _top_level(body: list[ast.stmt]) -> list[ast.stmt]:
    """The statements a module runs at import (into if/try blocks; not into functions or classes)."""
    out = []
    for node in body:
        out.append(node)
        if isinstance(node, ast.If | ast.Try):
            out += _top_level(node.body + node.orelse + getattr(node, "finalbody", []))
            for handler in getattr(node, "handlers", []):
                out += _top_level(handler.body)
    return out


def imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules `name` imports at module level."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in _top_level(ast.parse(path.read_text(encoding="utf-8")).body):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:  # `from pkg import mod` imports the module pkg.mod
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
    return {m for m in found if m in modules and m != name}


def cycle_from(start: str, graph: dict[str, set[str]]) -> list[str] | None:
    """A circle of imports through `start`, or None."""
    stack, seen = [(start, [start])], set()
    while stack:
        node, trail = stack.pop()
        for nxt in sorted(graph[node]):
            if nxt == start:
                return [*trail, start]
            if nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, [*trail, nxt]))
    return None


def test_no_module_of_rig_config_is_on_an_import_circle():
    modules = _modules()
    graph = {name: imports(name, path, modules) for name, path in modules.items()}
    config = sorted(m for m in modules if m == "rig.config" or m.startswith("rig.config."))
    assert len(config) > 10, config
    circles = {m: c for m in config if (c := cycle_from(m, graph)) is not None}
    assert not circles, "\n".join(" -> ".join(c) for c in circles.values())


def test_no_module_of_the_project_is_on_an_import_circle():
    """Issue 26's "done when": rig, firmware_protocol and sim_backend, every module (the screen and the
    supervisor, the kernel and rig/__init__ were the last host-side circles)."""
    modules = _modules()
    graph = {name: imports(name, path, modules) for name, path in modules.items()}
    assert {"rig.safety.screen", "rig.safety.supervisor", "rig.kernel", "sim_backend.simrig"} <= set(modules)
    circles = {m: c for m in sorted(modules) if (c := cycle_from(m, graph)) is not None}
    assert not circles, "\n".join(" -> ".join(c) for c in circles.values())


def test_the_section_modules_never_reach_for_the_whole_config():
    """A section imports base and the sections it is made of (plant holds sim's sensor), never root, parse or
    the package: what needs the whole config is in root."""
    modules = _modules()
    whole = {"rig.config", "rig.config.root", "rig.config.parse"}
    sections = [m for m in modules if m.startswith("rig.config.") and m not in whole]
    assert "rig.config.safety" in sections and "rig.config.faults" in sections
    for name in sections:
        assert not imports(name, modules[name], modules) & whole, name
    assert not {m for m in imports("rig.config.base", modules["rig.config.base"], modules)
                if m.startswith("rig.config")}


def test_the_walk_finds_a_circle_when_there_is_one(tmp_path):
    """The check can fail: two modules importing each other, one of them only for typing."""
    typing_only = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import b\n"
    (tmp_path / "a.py").write_text(typing_only)
    (tmp_path / "b.py").write_text("from .a import x\n")
    modules = {"p.a": tmp_path / "a.py", "p.b": tmp_path / "b.py"}
    graph = {n: imports(n, p, modules) for n, p in modules.items()}
    assert graph == {"p.a": {"p.b"}, "p.b": {"p.a"}}
    assert cycle_from("p.a", graph) == ["p.a", "p.b", "p.a"]
