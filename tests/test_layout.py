"""The package is laid out as the method (issue 21): one wing per stage, imports one way.

Each wing may import only itself and the wings the table allows (`../shared/DESIGN.md`,
"Shape of the repository"); nothing imports upward, no module imports itself back
round a circle (lazy imports inside functions count), and no function is a long room
of its own.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "strandrisk"
#: wing -> the wings it may import (besides itself)
ALLOWED = {
    "fields": set(),
    "sim": {"fields"},
    "reach": {"fields"},
    "ocean": {"fields", "sim"},
    "study": {"fields", "sim", "reach", "ocean"},
    "plotting": {"fields", "sim", "reach", "ocean", "study"},
    "repro": {"fields", "sim", "reach", "ocean", "study", "plotting"},
}
MAX_FUNCTION_LINES = 120


def modules():
    """{dotted name: path} of every module of the package."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = ("strandrisk", *p.relative_to(PACKAGE).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def imports(name, path):
    """The package modules that module ``name`` imports (anywhere in it)."""
    is_pkg = path.name == "__init__.py"
    known = modules()
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # ``from pkg import module`` depends on the module, not on pkg's __init__
            subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in known]
            targets = subs if len(subs) == len(node.names) else [mod, *subs]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        found.update(t for t in targets if t in known and t != name)
    return found


def wing(name):
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ALLOWED else None


def test_only_cli_and_init_at_the_top_and_the_seven_wings_exist():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert top == ["__init__.py", "cli.py"]
    for w in ALLOWED:
        init = PACKAGE / w / "__init__.py"
        assert init.is_file(), w
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc.split()) > 10, f"{w}/__init__.py: say the stage it implements"
    assert sorted(p.name for p in PACKAGE.iterdir() if p.is_dir() and
                  (p / "__init__.py").exists()) == sorted(ALLOWED)


def test_wings_import_only_the_wings_beside_them():
    bad = []
    for name, path in modules().items():
        w = wing(name)
        if w is None:  # cli, the package's __init__
            continue
        for dep in imports(name, path):
            d = wing(dep)
            if d is not None and d != w and d not in ALLOWED[w]:
                bad.append(f"{name} -> {dep}")
    assert not bad, bad


def test_no_import_circle():
    graph = {name: imports(name, path) for name, path in modules().items()}
    state, stack = {}, []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == "open":
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(m):]
                                                                     + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: p.name)
def test_no_function_over_120_lines(path):
    long = [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
            and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, long


def test_the_fixed_entry_points_import_from_their_wings():
    from strandrisk.fields import geostrophic_currents, load_obstacles, open_currents
    from strandrisk.ocean import SyntheticOcean
    from strandrisk.reach import solve_mtr
    from strandrisk.sim import simulate
    from strandrisk.study import load_results, stranding_z_test

    for f in (open_currents, load_obstacles, geostrophic_currents, SyntheticOcean, solve_mtr,
              simulate, load_results, stranding_z_test):
        assert f.__module__.split(".")[1] in ALLOWED, f
