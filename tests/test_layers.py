"""The house plan, read from the imports: each subpackage of fsi is a layer,
a module imports only from its own layer and the ones below it (imports
inside functions count too), and no module imports itself round a circle.
The backends (fsi.adapters) and the example scenes (fsi.scenarios) are
plugins found by entry point: the library never imports them by name."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: bottom to top; a module's layer is the first whose prefix it has
LAYERS = (
    ("fsi.config", "fsi.memory"),
    ("fsi.sph",),
    ("fsi.bodies",),
    ("fsi.build",),
    ("fsi.system",),
    ("fsi.run",),
    ("fsi.validation",),
    ("fsi.workflows",),
    ("fsi.cli", "fsi.__main__"),
    ("fsi.adapters", "fsi.scenarios"),   # plugins: may use any layer, used by none
)
TOP_OF_LIBRARY = len(LAYERS) - 2


def layer_of(module: str) -> int | None:
    if module == "fsi":
        return 0
    for rank, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    return None


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[0] in ("adapters", "scenarios"):
        parts.insert(0, "fsi")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def fsi_imports(path: Path) -> list[tuple[str, bool]]:
    """(module, at module level) for every fsi import in a file; `from X
    import name` counts X.name where that is a module of fsi."""
    module = module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    top_level = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            targets = [target] + [f"{target}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            if target == "fsi" or target.startswith("fsi."):
                found.append((target, id(node) in top_level))
    return found


def import_graph() -> dict[str, list[tuple[str, bool]]]:
    graph = {}
    for folder in ("fsi", "adapters", "scenarios"):
        for path in (ROOT / folder).rglob("*.py"):
            graph[module_name(path)] = fsi_imports(path)
    return graph


def upward_imports(graph, layer=layer_of) -> list[str]:
    """'importer -> imported' for each import of a higher layer (a plugin
    counts as above the whole library)."""
    found = []
    for importer, targets in graph.items():
        own = layer(importer)
        for target, _ in targets:
            rank = layer(target)
            if own is not None and rank is not None and rank > own:
                found.append(f"{importer} -> {target}")
    return found


def circles(graph) -> list[list[str]]:
    """The strongly connected groups of more than one module among the
    module-level imports (Tarjan's algorithm)."""
    edges = {m: sorted({t for t, top in targets if top and t in graph and t != m}) for m, targets in graph.items()}
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in edges[node]:
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))
    for node in edges:
        if node not in index:
            visit(node)
    return groups


def test_every_module_of_fsi_has_a_layer():
    assert [m for m in import_graph() if layer_of(m) is None] == []


def test_no_layer_imports_one_above_it():
    assert upward_imports(import_graph()) == []


def test_no_module_imports_itself_round_a_circle():
    assert circles(import_graph()) == []


def test_the_library_never_imports_a_backend_or_an_example_scene():
    graph = import_graph()
    found = [f"{m} -> {t}" for m, targets in graph.items() if layer_of(m) <= TOP_OF_LIBRARY
             for t, _ in targets if layer_of(t) > TOP_OF_LIBRARY]
    assert found == []


def test_the_checks_find_what_they_look_for():
    """A made-up graph with an upward import and a circle."""
    graph = {"fsi.sph.rates": [("fsi.system", False)], "fsi.system": [("fsi.sph.rates", True)],
             "fsi.run.a": [("fsi.run.b", True)], "fsi.run.b": [("fsi.run.a", True)]}
    assert upward_imports(graph) == ["fsi.sph.rates -> fsi.system"]
    assert circles(graph) == [["fsi.run.a", "fsi.run.b"]]
    assert fsi_imports(ROOT / "fsi" / "system.py")           # the real files are read
