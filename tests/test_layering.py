"""Imports in harness/ run one way: a part imports only the parts below it.

Order, bottom up (README, Architecture): abi, errors, locate, config, onboard,
backends, sim, analysis, montecarlo, report, cli. pysim never imports harness.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ORDER = ["harness.abi", "harness.errors", "harness.locate", "harness.config", "harness.onboard",
         "harness.backends", "harness.sim", "harness.analysis", "harness.montecarlo",
         "harness.report", "harness.cli"]
#: Modules that import nothing of harness and so may be used from any layer.
LEAVES = {"harness.report.atomic", "harness.report.tables"}
#: Reviewed exceptions: (importer, imported prefix) -> why.
ALLOWED = {
    ("harness.config", "harness.backends"): "the registry's names, to validate run.backend "
                                            "(harness.backends.__init__ holds data only)",
    ("harness.backends.can.refcache", "harness.sim"): "reference flights for the CAN tests "
                                                       "(to move beside the runner)",
    ("harness.backends.pil.flights", "harness.sim"): "PIL flights (to move beside the runner)",
    ("harness.montecarlo.cli", "harness.report.output"): "the montecarlo command writes its "
                                                         "results folder's manifest (command "
                                                         "code beside its engine)",
}


def _layer(mod: str) -> int | None:
    found = None
    for i, p in enumerate(ORDER):
        if mod == p or mod.startswith(p + "."):
            found = i
    return found


def _module(path: Path, root: Path = ROOT) -> str:
    mod = ".".join(path.relative_to(root).with_suffix("").parts)
    return mod.removesuffix(".__init__")


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def _upward(root: Path = ROOT) -> set[tuple[str, str]]:
    bad = set()
    for f in sorted((root / "harness").rglob("*.py")):
        me = _module(f, root)
        for imp in _imports(f):
            if not imp.startswith("harness.") or any(imp == x or imp.startswith(x + ".")
                                                     for x in LEAVES):
                continue
            lo, li = _layer(me), _layer(imp)
            if lo is not None and li is not None and li > lo and \
                    not any(me == a and (imp == b or imp.startswith(b + "."))
                            for a, b in ALLOWED):
                bad.add((me, imp))
    return bad


def test_harness_imports_run_one_way():
    assert _upward() == set()


def test_leaves_import_nothing_of_harness():
    for leaf in LEAVES:
        path = ROOT / (leaf.replace(".", "/") + ".py")
        assert not [i for i in _imports(path) if i.startswith("harness")], leaf


def test_pysim_never_imports_harness():
    for f in (ROOT / "pysim").rglob("*.py"):
        assert not [i for i in _imports(f) if i.split(".")[0] == "harness"], f


def test_the_check_sees_an_upward_import(tmp_path):
    (tmp_path / "harness" / "onboard").mkdir(parents=True)
    (tmp_path / "harness" / "onboard" / "x.py").write_text(
        "from harness.report.atomic import write_text\n"
        "from harness.config import Tuning\n"
        "def f():\n    from harness.sim.runner import run\n")
    assert _upward(tmp_path) == {("harness.onboard.x", "harness.sim.runner"),
                                 ("harness.onboard.x", "harness.sim.runner.run")}
