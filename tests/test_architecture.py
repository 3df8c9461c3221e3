"""The package's structure, read statically (no bpy needed): no import cycles in radiosity_addon, module-
level or lazy; the core never imports bpy; few modules at the top of core/; no commit hashes in the
manuals (history belongs in CHANGELOG.md and docs/bench/).

The import graph counts every import of a radiosity_addon module, at module level and inside
functions: `from . import x` imports the submodule x (or the package, if x is a name in its
__init__); `from .pkg import name` imports pkg/__init__ and, if name is a submodule, that too;
importing a.b.c also imports the packages a.b and a, except those that contain the importing module
(Python has started them before it runs the module). The one import left out is the lazy
`_modules()` of radiosity_addon/__init__.py, which registers the Blender layer."""
import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "radiosity_addon"
#: (module, function) whose imports are not counted: registration imports the Blender layer lazily.
ALLOWED_LAZY = {(PACKAGE, "_modules")}
#: Modules that exist only inside Blender: the core never imports them.
BLENDER_ONLY = ("bpy", "bpy_extras", "bmesh", "gpu", "mathutils", "bl_")
MAX_CORE_TOP_MODULES = 10


# ------------------------------------------------------------------------------------------ the graph
def package_modules(root, package):
    """{dotted name: path} of every module of `package` under `root` (packages by their __init__)."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_package(modules, name):
    return modules.get(name, Path()).name == "__init__.py"


def _imports(tree):
    """(node, enclosing function name or None) for every import statement of a module."""
    found = []

    def visit(node, function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                found.append((child, function))
            is_function = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            visit(child, function or (child.name if is_function else None))      # the outermost function
    visit(tree, None)
    return found


def _targets(modules, name, node):
    """The dotted names one import statement in module `name` imports (explicit targets only)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = name.split(".") if _is_package(modules, name) else name.split(".")[:-1]
        base = base[:len(base) - (node.level - 1)]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module
    submodules = [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in modules]
    if node.module is None and len(submodules) == len(node.names):
        return submodules                                     # from . import x, y: the submodules only
    return [module] + submodules


def import_graph(root, package, allowed_lazy=()):
    """({module: set of package modules it imports}, [(module, line, unresolved target)], [allowed used]).
    Implicit parent packages count unless they contain the importing module."""
    modules = package_modules(root, package)
    graph, unresolved, allowed = {m: set() for m in modules}, [], []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node, function in _imports(tree):
            if (name, function) in allowed_lazy:
                allowed.append((name, function))
                continue
            for target in _targets(modules, name, node):
                if target != package and not target.startswith(package + "."):
                    continue
                if target not in modules:
                    unresolved.append((name, node.lineno, target))
                    continue
                parts = target.split(".")
                parents = {".".join(parts[:k]) for k in range(1, len(parts))}
                own = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 2)}
                graph[name] |= {target} | (parents - own)
    return graph, unresolved, allowed


def find_cycles(graph):
    """One cycle [a, b, ..., a] through each strongly connected component that has one (Tarjan)."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            components.append(set(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    cycles = []
    for component in components:
        start = min(component)
        if len(component) == 1 and start not in graph.get(start, ()):
            continue
        # shortest way back to start inside the component (breadth first)
        previous, frontier = {start: None}, [start]
        while not any(start in graph[v] for v in frontier):
            step = []
            for v in frontier:
                for w in sorted(graph[v]):
                    if w in component and w not in previous:
                        previous[w] = v
                        step.append(w)
            frontier = step
        last = next(v for v in frontier if start in graph[v])
        path = [last]
        while path[-1] != start:
            path.append(previous[path[-1]])
        cycles.append(path[::-1] + [start])
    return cycles


# ------------------------------------------------------------------------------------------ (a) cycles
def test_the_cycle_finder_finds_every_cycle_and_only_cycles():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": set(), "d": {"c", "a"}}) == []
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"a"}, "b": set()}) == [["a", "a"]]
    found = find_cycles({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"e"}, "e": {"c", "x"}, "x": set()})
    assert sorted(found) == [["a", "b", "a"], ["c", "d", "e", "c"]]
    # a cycle inside a larger knot, entered from outside it
    knot = {"s": {"p"}, "p": {"q", "r"}, "q": {"r"}, "r": {"p"}}
    (cycle,) = find_cycles(knot)
    assert cycle[0] == cycle[-1] and all(b in knot[a] for a, b in zip(cycle, cycle[1:]))


def test_the_graph_counts_lazy_imports_and_submodules(tmp_path):
    """A synthetic package: a lazy import closes a cycle that the graph must show; `from . import x`
    imports the submodule, `from .pkg import name` the package's __init__ (and the submodule when
    name is one), and a package's own submodules do not import it back through their parents."""
    files = {
        "pkg/__init__.py": "from .a import f\n",
        "pkg/a.py": "from . import b\n\ndef f():\n    from .sub import g\n    return g\n",
        "pkg/b.py": "import os\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/c.py": "from .. import b\nfrom ..b import x\n",
        "pkg/sub/d.py": "def g():\n    from pkg.sub.c import y\n",
        "pkg/sub/e.py": "def h():\n    from ..a import f\n",
        "pkg/z.py": "from .sub import e\nfrom .missing import q\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    graph, unresolved, _ = import_graph(tmp_path, "pkg")
    assert graph["pkg"] == {"pkg.a"}
    assert graph["pkg.a"] == {"pkg.b", "pkg.sub"}
    assert graph["pkg.sub.c"] == {"pkg.b"}
    assert graph["pkg.sub.d"] == {"pkg.sub.c"}
    assert graph["pkg.sub.e"] == {"pkg.a"}
    assert graph["pkg.z"] == {"pkg.sub", "pkg.sub.e"}
    assert unresolved == [("pkg.z", 2, "pkg.missing")]
    assert find_cycles(graph) == []
    (tmp_path / "pkg/sub/__init__.py").write_text("def lazy():\n    from . import e\n")      # sub -> e -> a -> sub
    graph, _, _ = import_graph(tmp_path, "pkg")
    assert find_cycles(graph) == [["pkg.a", "pkg.sub", "pkg.sub.e", "pkg.a"]]
    graph, _, allowed = import_graph(tmp_path, "pkg", allowed_lazy={("pkg.sub", "lazy")})
    assert find_cycles(graph) == [] and allowed == [("pkg.sub", "lazy")]


def test_no_import_cycle_in_the_package():
    graph, unresolved, allowed = import_graph(ROOT, PACKAGE, ALLOWED_LAZY)
    assert len(graph) > 50 and graph[f"{PACKAGE}.core"]
    assert set(allowed) <= ALLOWED_LAZY
    cycles = find_cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_every_import_inside_the_package_resolves():
    _, unresolved, _ = import_graph(ROOT, PACKAGE, ALLOWED_LAZY)
    assert not unresolved, "\n".join(f"{m} line {line}: no module {t}" for m, line, t in unresolved)


# ------------------------------------------------------------------------------------------ (b) bpy
def _top_level_names(node):
    if isinstance(node, ast.Import):
        return [a.name.split(".")[0] for a in node.names]
    return [] if node.level else [node.module.split(".")[0]]


def test_the_core_never_imports_blender_and_mathutils_only_lazily_for_rays():
    """radiosity_addon/core imports no Blender module, at module level or in functions; mathutils
    only inside functions of core/rays/backends.py (the portable ray backend)."""
    bad, lazy_mathutils = [], []
    core = f"{PACKAGE}.core"
    for name, path in package_modules(ROOT, PACKAGE).items():
        if name != core and not name.startswith(core + "."):
            continue
        for node, function in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            for top in _top_level_names(node):
                if not any(top == b or (b.endswith("_") and top.startswith(b)) for b in BLENDER_ONLY):
                    continue
                if top == "mathutils" and function is not None and name == f"{core}.rays.backends":
                    lazy_mathutils.append(function)
                else:
                    bad.append(f"{name} line {node.lineno}: {top}" + (f" (in {function})" if function else ""))
    assert not bad, "the core imports Blender modules:\n" + "\n".join(bad)
    assert lazy_mathutils, "core/rays/backends.py no longer imports mathutils: update this test"


# ------------------------------------------------------------------------------------------ (c) size
def test_at_most_ten_modules_at_the_top_of_the_core():
    top = sorted(p.name for p in (ROOT / PACKAGE / "core").glob("*.py") if p.name != "__init__.py")
    assert len(top) <= MAX_CORE_TOP_MODULES, f"{len(top)} modules at the top of core/: {', '.join(top)}"


# ------------------------------------------------------------------------------------------ (d) manuals
HASH = re.compile(r"\b(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b")


def manuals():
    """README.md and the Markdown files under docs/, without docs/bench/ and any CHANGELOG.md."""
    paths = [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))
    return [p for p in paths if p.exists() and "bench" not in p.relative_to(ROOT).parts[1:-1]
            and p.name != "CHANGELOG.md"]


def test_the_hash_pattern():
    text = "at 881c8b7 (2026-12-21), 0123456789abcdef0123456789abcdef01234567, 1234567, deadbeef, 100000000"
    assert HASH.findall(text) == ["881c8b7", "0123456789abcdef0123456789abcdef01234567"]
    assert HASH.findall("a1b2c3d") == ["a1b2c3d"]
    assert not HASH.findall("abc1234x, abc123 (6), ABCDEF12, 0x1f2e3d4c, 2026-12-21, 1e-10, " + "ab12" * 11)


def test_no_commit_hashes_in_the_manuals():
    assert any(p.name == "README.md" for p in manuals())
    found = [f"{p.relative_to(ROOT)}:{i}: {h}" for p in manuals()
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) for h in HASH.findall(line)]
    assert not found, f"{len(found)} commit hashes (history goes to CHANGELOG.md or docs/bench/):\n" + "\n".join(found)


if __name__ == "__main__":
    pytest.main([__file__, "-q"])
