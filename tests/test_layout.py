"""The code's layout: imports point one way, from the command line down to the two solvers.

Read from the source (every ``import``, lazy ones inside functions included), not by importing.
"""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: the units of the layout, lowest first; a unit may import only units below it
LAYERS = (
    {"fem", "lattice"},
    {"fem_vs_lattice.results", "fem_vs_lattice.physics", "fem_vs_lattice.memory", "fem_vs_lattice.artefacts"},
    {"fem_vs_lattice.store"},
    {"fem_vs_lattice.provenance", "fem_vs_lattice.paths"},
    {"fem_vs_lattice.scenes"},
    {"fem_vs_lattice.mpi_launch"},
    {"fem_vs_lattice.studies"},
    {"fem_vs_lattice.report"},
    {"fem_vs_lattice.cli"},
    {"fem_vs_lattice.__main__"},
)
LEVEL = {unit: i for i, units in enumerate(LAYERS) for unit in units}


def _unit(module):
    """The layout unit of a dotted module name: a solver package, or a subpackage or top-level
    module of fem_vs_lattice; None for anything else (numpy, the package's own __init__)."""
    parts = module.split(".")
    if parts[0] in ("fem", "lattice"):
        return parts[0]
    if parts[0] == "fem_vs_lattice" and len(parts) > 1 and parts[1] != "__init__":
        return f"fem_vs_lattice.{parts[1]}"
    return None


def _imports(path, root=ROOT):
    """Dotted names of every module ``path`` imports (``from a import b`` gives a.b as well:
    b may be a module)."""
    module = ".".join(path.relative_to(root).with_suffix("").parts)
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module.split(".")[:-node.level]     # an __init__ counts as a module of its package
                base = ".".join(package + ([node.module] if node.module else []))
            out.append(base)
            out += [f"{base}.{a.name}" for a in node.names]
    return module, out


def _edges(root=ROOT):
    edges = set()
    for package in ("fem", "lattice", "fem_vs_lattice"):
        for path in sorted((root / package).rglob("*.py")):
            module, imported = _imports(path, root)
            source = _unit(module)
            if source is None:
                continue
            for name in imported:
                target = _unit(name)
                if target is not None and target != source:
                    edges.add((source, target))
    return edges


def test_every_unit_of_the_code_is_placed_in_a_layer():
    units = {_unit(".".join(p.relative_to(ROOT).with_suffix("").parts))
             for package in ("fem", "lattice", "fem_vs_lattice") for p in (ROOT / package).rglob("*.py")}
    assert units - {None} <= set(LEVEL), f"not in LAYERS: {sorted(units - {None} - set(LEVEL))}"


def test_imports_point_down_the_layers_only():
    upward = sorted(f"{a} imports {b}" for a, b in _edges() if LEVEL[b] >= LEVEL[a])
    assert not upward, "imports against the layout: " + "; ".join(upward)


def test_the_solver_packages_know_neither_each_other_nor_the_project():
    for a, b in _edges():
        if a in ("fem", "lattice"):
            raise AssertionError(f"{a} imports {b}")


def test_the_layout_check_sees_lazy_and_relative_imports(tmp_path):
    """The reader itself, on a made-up tree: an import inside a function and a relative one are
    edges, and an upward one is found."""
    (tmp_path / "fem").mkdir()
    (tmp_path / "fem" / "a.py").write_text("def f():\n    from lattice import engine\n")
    (tmp_path / "fem_vs_lattice" / "physics").mkdir(parents=True)
    (tmp_path / "fem_vs_lattice" / "physics" / "b.py").write_text("from ..report import tools\n")
    edges = _edges(tmp_path)
    assert edges == {("fem", "lattice"), ("fem_vs_lattice.physics", "fem_vs_lattice.report")}
