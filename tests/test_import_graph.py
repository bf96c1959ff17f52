"""The import graph of hddbench/ (tests/import_graph.py): no circles, imports that point down.

Function-level imports count; ``if TYPE_CHECKING:`` blocks do not; a string naming a package
module (what ``importlib.import_module`` is handed) counts as an import too.
"""

from __future__ import annotations

import import_graph as g

#: imports that still run up a layer (each one a known piece of the restructuring still to do;
#: the list may only shrink): the NSS experiment model in config.py, the NSS plant tables the
#: sdhinf designer rebuilds its design model from, the NSS disturbances the core's memo and
#: analysis reach, and the sweep cases/context the problems' hooks use.
KNOWN_UPWARD = {
    "hddbench.config -> hddbench.problems.nss_common.disturbances",
    "hddbench.config -> hddbench.problems.nss_common.plants",
    "hddbench.controllers.sdhinf.design -> hddbench.problems.nss_common.plants",
    "hddbench.controllers.sdhinf.design_model -> hddbench.problems.nss_common.plants",
    "hddbench.core.analysis -> hddbench.problems.nss_common.disturbances",
    "hddbench.core.memo -> hddbench.problems.nss_common.disturbances",
    "hddbench.problems.ieej_ds.sweep -> hddbench.tasks.sweep.cases",
    "hddbench.problems.ieej_ds.sweep -> hddbench.tasks.sweep.compute",
    "hddbench.problems.nss_seek.sweep -> hddbench.tasks.sweep.cases",
    "hddbench.problems.nss_tf.sweep -> hddbench.tasks.sweep.cases",
    "hddbench.problems.nss_tf.sweep -> hddbench.tasks.sweep.compute",
}
#: imports of one problem package from another (the NSS run folder, feedback design and report
#: helpers that still live in nss_tf; the list may only shrink)
KNOWN_CROSS = {
    "hddbench.problems.ieej_ds.problem -> hddbench.problems.nss_tf.problem",
    "hddbench.problems.ieej_ds.problem -> hddbench.problems.nss_tf.report",
    "hddbench.problems.ieej_ds.report -> hddbench.problems.nss_tf.report",
    "hddbench.problems.ieej_ds.run -> hddbench.problems.nss_tf.run",
    "hddbench.problems.ieej_ds.sweep -> hddbench.problems.nss_tf.run",
    "hddbench.problems.nss_seek.command -> hddbench.problems.nss_tf.run",
    "hddbench.problems.nss_seek.report -> hddbench.problems.nss_tf.report",
    "hddbench.problems.nss_seek.run -> hddbench.problems.nss_tf.run",
    "hddbench.problems.nss_seek.sweep -> hddbench.problems.nss_tf.run",
    "hddbench.problems.nss_tf.report -> hddbench.problems.ieej_ds.report",
}
#: circles still closed by function-level imports (the list may only shrink)
KNOWN_CIRCLES = [
    ["hddbench.core.loop", "hddbench.core.memo"],
    ["hddbench.problems.ieej_ds.report", "hddbench.problems.nss_tf.report"],
    ["hddbench.problems.nss_common.disturbances",
     "hddbench.problems.nss_common.flutter_coefficients"],
    ["hddbench.problems.nss_seek.feedforward", "hddbench.problems.nss_seek.fsc"],
]


def test_the_reader_sees_function_level_imports_and_skips_type_checking(tmp_path):
    pkg = tmp_path / "hddbench"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from . import c\n"
        "def f():\n    from .sub import b\n"
    )
    (pkg / "c.py").write_text("X = 'hddbench.a:f'\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from .. import a\n")
    imports, strings = g.graph(pkg)
    assert imports["hddbench.a"] == {"hddbench.sub.b"}  # c only under TYPE_CHECKING
    assert strings["hddbench.c"] == {"hddbench.a"}
    assert g.circles(imports) == [["hddbench.a", "hddbench.sub.b"]]


def test_no_new_circles():
    imports, strings = g.graph()
    both = {m: imports[m] | strings[m] for m in imports}
    found = g.circles(imports)
    assert [c for c in found if c not in KNOWN_CIRCLES] == []
    assert len(found) <= len(KNOWN_CIRCLES)
    # the registry's strings close no circle: only the package face and the registry name modules
    namers = {m for m, t in strings.items() if t}
    assert namers <= {"hddbench", "hddbench.problems", "hddbench.controllers.kinds"}
    # the lazy names of the package face and the controller kinds close no circle; the registry's
    # close one, through the problems' sweep hooks importing tasks/sweep (KNOWN_UPWARD)
    extra = [c for c in g.circles(both) if c not in found]
    assert len(extra) <= 1 and all("hddbench.tasks.sweep.compute" in c for c in extra)


def test_no_new_upward_imports_and_no_problem_imports_another():
    imports, _ = g.graph()
    up = set(g.upward(imports))
    assert up - KNOWN_UPWARD == set()
    assert set(g.cross_problem(imports)) - KNOWN_CROSS == set()


def test_only_the_registry_names_problem_modules_by_string():
    _, strings = g.graph()
    naming = {m for m, targets in strings.items()
              if any(t.startswith("hddbench.problems.") for t in targets)}
    assert naming <= {"hddbench.problems"}
