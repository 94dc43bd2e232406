"""The house: the package's imports form layers (each module imports only from
its own layer or below) with no circle; no source file is over 300 lines; only
the geometry package asks what kind of geometry a run has."""

import ast
import os
import re

import pytest

from conftest import ROOT

pytestmark = pytest.mark.one_process(reason="reads the source files")

#: the layers, bottom first (a module's layer is that of the longest prefix it has)
LAYERS = (
    ("dolfinx_halo.compat", "dolfinx_halo.parameters", "dolfinx_halo.units", "dolfinx_halo.exact",
     "dolfinx_halo.convergence", "dolfinx_halo.version", "dolfinx_halo.forms", "dolfinx_halo.schedule"),
    ("dolfinx_halo.evaluation", "dolfinx_halo.centre", "dolfinx_halo.solvers", "dolfinx_halo.start"),
    ("dolfinx_halo.io",),
    ("dolfinx_halo.geometry",),
    ("dolfinx_halo.model",),
    ("dolfinx_halo.driver",),
    ("dolfinx_halo.case", "dolfinx_halo.report"),
    ("dolfinx_halo.simulation",),
    ("dolfinx_halo.studies",),
    ("dolfinx_halo.scenes", "dolfinx_halo.demos"),
    ("dolfinx_halo",),  # the package's face, the public API: Case, Parameters, run, resume, Result, api.py
    ("dolfinx_halo.cli", "dolfinx_halo.__main__"),
)
#: where the source of each package lives (pyproject's package-dir)
TREES = {"dolfinx_halo": "dolfinx_halo", "dolfinx_halo.forms": "forms", "dolfinx_halo.demos": "demos"}


def modules():
    """{module name: path} of every source file of the package."""
    found = {}
    for package, folder in TREES.items():
        base = os.path.join(ROOT, folder)
        for dirpath, _, files in os.walk(base):
            for f in files:
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(dirpath, f), base)[:-3].replace(os.sep, ".")
                    name = package if rel == "__init__" else f"{package}.{rel.removesuffix('.__init__')}"
                    found[name] = os.path.join(dirpath, f)
    return found


def imports(name, path, known):
    """The package modules that ``name`` imports (anywhere in the file)."""
    tree = ast.parse(open(path).read())
    package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module
            targets = [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in known else prefix for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in known)
    return out - {name}


def layer(name):
    best = None
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (name == p or name.startswith(p + ".")) and (best is None or len(p) > len(best[1])):
                best = (i, p)
    assert best is not None, f"{name} is in no layer"
    return best[0]


@pytest.fixture(scope="module")
def graph():
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def test_imports_never_point_up(graph):
    upward = [f"{a} -> {b}" for a, targets in graph.items() for b in targets if layer(b) > layer(a)]
    assert not upward, "imports from a higher layer:\n" + "\n".join(sorted(upward))


def test_imports_have_no_circle(graph):
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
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
            if len(component) > 1:
                circles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_no_source_file_is_over_300_lines():
    long = {path: n for path in modules().values() if (n := len(open(path).read().splitlines())) > 300}
    assert not long, long


#: the one module outside the geometry package that asks what kind of geometry a run has: it keys the
#: driver's choices (how to solve, probe, refine) on the geometry's answers, once
POLICY = "dolfinx_halo.driver.policy"


def test_only_the_geometry_package_asks_what_kind_of_geometry_a_run_has():
    """No branch on `radial`, a shape string or the mesh's dimension standing for one, and no list of
    the radial geometries' names (geometry.RADIAL is the list), but in the driver's policy."""
    pattern = re.compile(r"\b(if|elif|while|and|or|not)\b[^#\n]*(\.radial\b|\[.radial.\]|shape ==|"
                         r"topology\.dim [!=]= [123]\b|\.shape != )|\bif [^#\n]*radial\b|"
                         r"[\"']strip[\"'],\s*[\"']cylinder[\"'],\s*[\"']sphere[\"']")  # (a list of the radial names)
    where = []
    for name, path in modules().items():
        if name.startswith("dolfinx_halo.geometry") or name == POLICY:
            continue
        for k, line in enumerate(open(path), 1):
            if pattern.search(line):
                where.append(f"{path}:{k}: {line.strip()}")
    assert not where, "\n".join(where)


def test_a_geometry_holds_its_domain_not_the_drivers_choices():
    """How a run is solved, probed and refined on a geometry is the driver's policy
    (driver/policy.py), not a member of any geometry (issue 40, item 2)."""
    import inspect

    from dolfinx_halo.driver.policy import Policy, RadialPolicy, policy_for
    from dolfinx_halo.geometry import GEOMETRIES

    choices = {name for cls in (Policy, RadialPolicy) for name, _ in inspect.getmembers(cls)
               if not name.startswith("_")}
    assert {"steady_solver", "probe_cells", "finer_cells", "newton_globalisation"} <= choices
    for geometry in GEOMETRIES.values():
        held = choices & set(dir(geometry))
        assert not held, (geometry.name, held)
        assert isinstance(policy_for(geometry), RadialPolicy) == geometry.radial


def test_the_geometry_base_holds_the_domain_and_each_concern_has_its_module():
    """base.py's Geometry holds the domain (under ~20 members, issue 40 item 2); meshing, the forms'
    spaces, the boundary data, sampling and demo_merge's questions are a module each, and no member
    is written in two of them."""
    from dolfinx_halo.geometry.base import Geometry

    own = [k for k in vars(Geometry) if not k.startswith("__")]
    assert len(own) <= 20, own
    parts = Geometry.__mro__[1:-1]
    assert {c.__module__ for c in parts} == {f"dolfinx_halo.geometry.{m}" for m in
                                              ("meshes", "discretisation", "boundary", "output", "merging")}
    written = [k for c in (Geometry, *parts) for k in vars(c) if not k.startswith("__")]
    assert len(written) == len(set(written)), sorted(k for k in set(written) if written.count(k) > 1)


def test_only_the_scheduler_deals_work_to_ranks():
    """Independent jobs reach the ranks through dolfinx_halo/schedule.py only: no `[rank::size]`
    slice, no `range(comm.rank, ...)`, no communicator split elsewhere."""
    pattern = re.compile(r"rank\s*::|::\s*\w*\.?size\b|range\(\s*\w*\.?rank\s*,|\.Split\(")
    where = [f"{path}:{k}: {line.strip()}" for name, path in modules().items() if name != "dolfinx_halo.schedule"
             for k, line in enumerate(open(path), 1) if pattern.search(line)]
    assert not where, "\n".join(where)


def test_forms_and_demos_are_imported_by_their_full_names():
    """forms/ and demos/ become dolfinx_halo.forms and dolfinx_halo.demos at install (pyproject's
    package-dir): a relative import of them reads as an upward one, so none is written."""
    pattern = re.compile(r"^\s*from \.+\s*import\s+(forms|demos)\b|^\s*from \.+(forms|demos)\b")
    where = [f"{path}:{k}: {line.strip()}" for name, path in modules().items()
             if not name.startswith(("dolfinx_halo.forms", "dolfinx_halo.demos"))
             for k, line in enumerate(open(path), 1) if pattern.search(line)]
    assert not where, "\n".join(where)


def test_a_case_becomes_a_model_in_one_place():
    """Case.model is the one road from a Case to a Model: no `Model(case.geometry_object(), ...)`
    elsewhere."""
    pattern = re.compile(r"Model\(\s*\w+\.geometry_object\(\)")
    where = [f"{path}:{k}: {line.strip()}" for name, path in modules().items() if name != "dolfinx_halo.case"
             for k, line in enumerate(open(path), 1) if pattern.search(line)]
    assert not where, "\n".join(where)


def test_a_run_writes_its_folder_through_one_object():
    """simulation.py and scenes.py hand one RunFolder down (io/runfolder.py): no path joined
    into the run's folder, no `out is not None`, no case.json or summary.json written there."""
    pattern = re.compile(r"os\.path\.join\(\s*out\b|\bout is (not )?None|write_json\(|write_csv\(|shutil\.rmtree")
    where = [f"{path}:{k}: {line.strip()}" for name, path in modules().items()
             if name in ("dolfinx_halo.simulation", "dolfinx_halo.scenes")
             for k, line in enumerate(open(path), 1) if pattern.search(line)]
    assert not where, "\n".join(where)


def test_a_package_init_is_its_face_not_its_work():
    """An __init__.py names what its package offers (imports, constants, a docstring): no
    function or class in it over 12 lines (the work sits in a module named for it)."""
    where = [f"{path}:{node.lineno}: {node.name} ({node.end_lineno - node.lineno + 1} lines)"
             for name, path in modules().items() if path.endswith("__init__.py")
             for node in ast.parse(open(path).read()).body
             if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.end_lineno - node.lineno + 1 > 12]
    assert not where, "\n".join(where)


def test_every_public_function_says_what_it_returns():
    """A public function or method (no leading underscore) carries a return annotation (mypy over
    the package then checks its body: tests/test_types.py)."""
    where = [f"{path}:{node.lineno}: {node.name}" for path in modules().values()
             for node in ast.walk(ast.parse(open(path).read()))
             if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_")
             and node.returns is None]
    assert not where, "\n".join(where)


def test_the_layers_name_every_package():
    """Every module has a layer (a new package must be placed in the house)."""
    for name in modules():
        layer(name)


def _functions(path):
    """(name, lines) of every function in the file at ``path``."""
    tree = ast.parse(open(path).read())
    return [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def test_the_command_line_is_a_table_of_short_functions():
    """cli/: one Command a command (dolfinx_halo.cli.commands), no function over 60 lines,
    and main never branches on a command's name."""
    long = [f"{name}.{f}: {n} lines" for name, path in modules().items() if name.startswith("dolfinx_halo.cli")
            for f, n in _functions(path) if n > 60]
    assert not long, long
    source = open(os.path.join(ROOT, "dolfinx_halo", "cli", "__init__.py")).read()
    assert not re.search(r"args\.command (==|in) ", source), "main branches on the command's name"


def _module_of(path):
    """The module name a README map path stands for (None: not package source)."""
    for package, folder in sorted(TREES.items(), key=lambda kv: -len(kv[1])):
        if path == folder or path.startswith(folder + "/"):
            rel = path[len(folder):].strip("/").removesuffix(".py").removesuffix("/__init__")
            rel = "" if rel == "__init__" else rel
            return package + ("." + rel.replace("/", ".") if rel else "")
    return None


def test_the_readme_map_follows_the_layers():
    """README.md's 'Where things are' table names paths that exist, top floor first in
    the order of LAYERS, and every layer's packages and modules have a row."""
    text = open(os.path.join(ROOT, "README.md")).read()
    section = text[text.index("## Where things are"):]
    section = section[:section.index("\n## ", 4)]
    paths = re.findall(r"^\| `([^`]+)` \|", section, flags=re.M)
    assert len(paths) >= 20, paths
    missing = [p for p in paths if not os.path.exists(os.path.join(ROOT, p.rstrip("/")))]
    assert not missing, f"the map names paths that do not exist: {missing}"
    named = [(p, _module_of(p.rstrip("/"))) for p in paths]
    floors = [(p, layer(m)) for p, m in named if m is not None]
    down = [f"{a} ({la}) above {b} ({lb})" for (a, la), (b, lb) in zip(floors, floors[1:]) if lb > la]
    assert not down, "the map is not top floor first: " + "; ".join(down)
    modules_named = {m for _, m in named if m}
    unnamed = [p for prefixes in LAYERS for p in prefixes if p not in modules_named
               and p not in ("dolfinx_halo.__main__",)]
    assert not unnamed, f"layers without a row in the README map: {unnamed}"


def test_one_road_every_study_runs_cases(graph):
    """The studies reach a steady state or a time run only through
    dolfinx_halo.simulation.run (one road: its tolerance, checks, peak and profile):
    none imports a strategy or a solver (the solvers package's SolverError, an
    exception, excepted)."""
    banned = ("dolfinx_halo.driver.strategies", "dolfinx_halo.solvers.")
    direct = [f"{a} -> {b}" for a, targets in graph.items() if a.startswith("dolfinx_halo.studies")
              for b in targets if b.startswith(banned)]
    assert not direct, "studies that bypass run():\n" + "\n".join(sorted(direct))
    source = {name: open(path).read() for name, path in modules().items() if name.startswith("dolfinx_halo.studies")}
    assert not [n for n, text in source.items() if "run_strategy" in text], "run_strategy in a study"


def test_strategies_are_configured_from_one_options_object():
    """Each strategy is built from the Case's Options (Case.options), never from the Case."""
    from dolfinx_halo.case import Case
    from dolfinx_halo.driver.strategies import STRATEGIES, Continuation, Options

    for cls in [*STRATEGIES.values(), Continuation]:
        assert "from_options" in vars(cls), cls
    options = Case(geometry="sphere", steady=True).options()
    assert isinstance(options, Options) and options.newton_tol == 1e-10
    driver = [p for n, p in modules().items() if n.startswith("dolfinx_halo.driver")]
    assert not [p for p in driver if re.search(r"\bcase\.[a-z_]+\b(?! ?=)", open(p).read().split('"""', 2)[-1])]


def test_every_package_is_in_pyprojects_list():
    """A package missing from [tool.setuptools] packages works in the editable install and is left
    out of a wheel (dolfinx_halo.studies.fit was, at first)."""
    import tomllib

    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        listed = set(tomllib.load(f)["tool"]["setuptools"]["packages"])
    found = set()
    for package, folder in TREES.items():
        base = os.path.join(ROOT, folder)
        for dirpath, _, files in os.walk(base):
            if "__init__.py" in files:
                rel = os.path.relpath(dirpath, base)
                found.add(package if rel == "." else f"{package}.{rel.replace(os.sep, '.')}")
    assert found == listed, f"in the tree, not listed: {sorted(found - listed)}; listed, not there: {sorted(listed - found)}"
