"""Sphinx helpers of the hddbench docs: the config reference and robust cross-references.

``{hddbench-config-reference}`` (a directive) writes the reference of every YAML section from
the pydantic models themselves, at build time: the models are found by walking the
``hddbench`` package, so a model that moves, a key that is added or a default that changes is
in the next build without editing a page.  Our own generator rather than autodoc_pydantic: the
reference is of the keys a user writes in YAML (names, types as YAML calls them, defaults,
bounds, units from the field descriptions), grouped under the file or controller ``kind`` that
uses them, not of the Python classes with their validators.

The ``missing-reference`` handler resolves a Python cross-reference whose module path is stale
(``hddbench.x.Name`` after ``Name`` moved to ``hddbench.core.x``) when exactly one documented
object has that dotted tail, and prints a reference to a real but undocumented object (a module
constant) as plain text; a reference to nothing stays broken and ``-n -W`` fails the build.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import types
import typing
from collections.abc import Iterator
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

# --------------------------------------------------------------------------- model discovery


def _modules(package: str = "hddbench") -> Iterator[types.ModuleType]:
    """Every importable module of the package, in a stable order."""
    root = importlib.import_module(package)
    yield root
    names = sorted(m.name for m in pkgutil.walk_packages(root.__path__, package + "."))
    for name in names:
        if name.rsplit(".", 1)[-1].startswith("_") or name.endswith("__main__"):
            continue
        yield importlib.import_module(name)


def config_models() -> list[type]:
    """Every public pydantic model defined in hddbench that has fields (the config sections)."""
    from pydantic import BaseModel

    seen: dict[str, type] = {}
    for mod in _modules():
        for name, obj in vars(mod).items():
            if (isinstance(obj, type) and issubclass(obj, BaseModel) and obj is not BaseModel
                    and obj.__module__ == mod.__name__ and not name.startswith("_")
                    and obj.model_fields):
                seen[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return list(seen.values())


def _label(model: type) -> str:
    """The model's name as a ``config-section`` object (linked with ``:config:``)."""
    return f"{model.__module__}.{model.__qualname__}"


def _nested(annotation: Any) -> Iterator[type]:
    """The models an annotation refers to (inside lists, unions, mappings)."""
    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for arg in typing.get_args(annotation):
        yield from _nested(arg)


# --------------------------------------------------------------------------- rendering
_SCALARS = {str: "string", int: "integer", float: "number", bool: "boolean", type(None): "null"}


def _type_text(annotation: Any, labels: dict[type, str]) -> str:
    """An annotation as a YAML user reads it, with links to nested sections."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if annotation in _SCALARS:
        return _SCALARS[annotation]
    if annotation is Any:
        return "any"
    if origin is typing.Annotated:
        return _type_text(args[0], labels)
    if origin is typing.Literal:
        return "one of " + ", ".join(f"``{a!r}``" if not isinstance(a, str) else f"``{a}``"
                                     for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_text(a, labels) for a in args)
    if origin in (list, tuple, set, frozenset) or origin is typing.Sequence:
        inner = [a for a in args if a is not Ellipsis]
        return "list of " + (" / ".join(_type_text(a, labels) for a in inner) if inner else "any")
    if origin is dict or origin is typing.Mapping:
        if len(args) == 2:
            return f"mapping of {_type_text(args[0], labels)} to {_type_text(args[1], labels)}"
        return "mapping"
    if isinstance(annotation, type) and annotation in labels:
        return f":config:`{annotation.__name__} <{labels[annotation]}>`"
    name = getattr(annotation, "__name__", None) or str(annotation)
    return f"``{name}``"


_BOUNDS = (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤"), ("multiple_of", "multiple of"),
           ("min_length", "at least"), ("max_length", "at most"))


def _bounds(field: Any) -> str:
    out = []
    for meta in field.metadata:
        for attr, word in _BOUNDS:
            value = getattr(meta, attr, None)
            if value is None:
                continue
            if attr == "min_length" and value == 1:
                out.append("not empty")
            elif attr.endswith("length"):
                out.append(f"{word} {value} items")
            else:
                out.append(f"{word} {value:g}" if isinstance(value, float) else f"{word} {value}")
    return ", ".join(out)


def _default(field: Any) -> str:
    from pydantic import BaseModel
    from pydantic_core import PydanticUndefined

    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        value = field.default_factory()
    elif field.default is PydanticUndefined:
        return "**required**"
    else:
        value = field.default
    if isinstance(value, BaseModel):
        return "its defaults"
    if value is None:
        return "none"
    text = repr(value) if not isinstance(value, str) else (value or '""')
    return f"``{text}``" if len(text) < 60 else "(long)"


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("*", "\\*")


def _first_paragraph(doc: str | None) -> str:
    if not doc:
        return ""
    import inspect

    return inspect.cleandoc(doc).split("\n\n", 1)[0]


def model_rst(model: type, labels: dict[type, str], heading: str, underline: str) -> list[str]:
    """One model: a labelled section with its docstring and a table of its keys."""
    lines = [heading, underline * max(len(heading), 3), "", f".. config-section:: {labels[model]}",
             ""]
    doc = _first_paragraph(model.__doc__)
    if doc:
        lines += [*doc.splitlines(), ""]
    lines += [".. list-table::", "   :header-rows: 1", "   :widths: 18 30 14 38", "",
              "   * - key", "     - type", "     - default", "     - meaning"]
    for name, field in model.model_fields.items():
        key = field.alias or name
        meaning = _escape(field.description or "")
        bound = _bounds(field)
        if bound:
            meaning = f"{meaning} ({bound})" if meaning else bound
        lines += [f"   * - ``{key}``", f"     - {_type_text(field.annotation, labels)}",
                  f"     - {_default(field)}", f"     - {meaning}"]
    lines.append("")
    return lines


def config_reference_rst() -> list[str]:
    """The whole config reference: experiment files, controller kinds, then every other model."""
    from hddbench.controllers.kinds import controller_kind, controller_kind_names

    models = config_models()
    labels = {m: _label(m) for m in models}
    kinds = {controller_kind(k).config_model: k for k in controller_kind_names()}
    tops = [m for m in models if m.__name__.endswith("ExperimentFile")]
    done: set[type] = set()
    lines: list[str] = []

    def walk(model: type, heading: str) -> None:
        if model in done or model not in labels:
            return
        done.add(model)
        lines.extend(model_rst(model, labels, heading, "-"))
        for field in model.model_fields.values():
            for sub in _nested(field.annotation):
                walk(sub, f"{sub.__name__} (in {model.__name__})")

    lines += ["Experiment files", "================", "",
              "The top level of an experiment YAML and the sections it nests.", ""]
    for model in tops:
        walk(model, f"{model.__name__}: the top level")
    lines += ["Controller kinds", "================", "",
              "A controller file (or the ``controller:`` mapping of an experiment) names its "
              "``kind``; the other keys are those of that kind's model.", ""]
    for model, kind in sorted(kinds.items(), key=lambda mk: mk[1]):
        walk(model, f"kind: {kind}")
    rest = [m for m in models if m not in done]
    if rest:
        lines += ["Other sections", "==============", ""]
        for model in rest:
            walk(model, model.__name__)
    return lines


# --------------------------------------------------------------------------- CLI reference


def _commands(group: Any, ctx: Any, path: list[str]) -> Iterator[tuple[list[str], Any, Any]]:
    """Every command under a click group (Typer's), depth first, with its context."""
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        if cmd is None or getattr(cmd, "hidden", False):
            continue
        sub = cmd.make_context(name, [], parent=ctx, resilient_parsing=True)
        yield [*path, name], cmd, sub
        if hasattr(cmd, "list_commands"):
            yield from _commands(cmd, sub, [*path, name])


def _rst_text(text: str) -> list[str]:
    """A help text as RST: literal where it looks like code, escaped otherwise."""
    out = []
    for line in (text or "").strip().splitlines():
        out.append(_escape(line).replace("`", "``").replace("````", "``"))
    return out


def cli_reference_rst() -> list[str]:
    """Usage, help and options of every ``hddbench`` command, read off the command objects."""
    import typer

    from hddbench.cli import app

    group = typer.main.get_command(app)
    ctx = group.make_context("hddbench", [], resilient_parsing=True)
    lines: list[str] = []
    for path, cmd, sub in _commands(group, ctx, ["hddbench"]):
        title = " ".join(path)
        lines += [f".. _cli-{'-'.join(path[1:])}:", "", f"``{title}``",
                  "-" * (len(title) + 4), "", "::", "", "   " + cmd.get_usage(sub).strip(), ""]
        lines += [*_rst_text(cmd.help or cmd.short_help or ""), ""]
        records = [p.get_help_record(sub) for p in cmd.get_params(sub)]
        records = [r for r in records if r is not None]
        if records:
            lines += [".. list-table::", "   :header-rows: 1", "   :widths: 35 65", "",
                      "   * - argument or option", "     - meaning"]
            for opts, help_text in records:
                lines += [f"   * - ``{opts}``", f"     - {' '.join(_rst_text(help_text)) or ' '}"]
            lines.append("")
        arguments = [p for p in cmd.get_params(sub) if p.param_type_name == "argument"]
        if arguments:
            names = ", ".join(f"``{(p.name or '').upper()}``" for p in arguments)
            lines += [f"Arguments: {names}.", ""]
    return lines


class _GeneratedRst(SphinxDirective):
    """A directive whose content is RST generated from the code."""

    has_content = False

    def lines(self) -> list[str]:  # pragma: no cover - overridden
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        from sphinx.util.nodes import nested_parse_with_titles

        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(self.lines(), source=self.name),
                                 container)
        return list(container.children)


class ConfigReference(_GeneratedRst):
    """``{hddbench-config-reference}``: the generated reference of every config section."""

    def lines(self) -> list[str]:
        return config_reference_rst()


class CliReference(_GeneratedRst):
    """``{hddbench-cli-reference}``: every command's usage, help and options."""

    def lines(self) -> list[str]:
        return cli_reference_rst()


# --------------------------------------------------------------------------- cross-references


def _resolve_moved(app: Sphinx, env: Any, node: Any, contnode: Any) -> Any:
    """Resolve ``hddbench.old.path.Name`` by its unique dotted tail among documented objects."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    if not target.startswith("hddbench") or "." not in target:
        return None
    domain = env.get_domain("py")
    tail = "." + ".".join(target.split(".")[-2:]) if target.count(".") > 1 else "." + target
    short = "." + target.rsplit(".", 1)[-1]
    for suffix in (tail, short):
        hits = [name for name, *_ in domain.get_objects() if name.endswith(suffix)]
        if len(hits) == 1:
            from sphinx.util.nodes import make_refnode

            obj = domain.objects[hits[0]]
            return make_refnode(app.builder, node["refdoc"], obj.docname, obj.node_id, contnode,
                                hits[0])
    if _exists(target):
        return contnode  # a real object autodoc does not show (a constant, a private helper)
    return None


def _exists(dotted: str) -> bool:
    """Whether ``dotted`` names an importable module or an attribute of one."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


# --------------------------------------------------------------------------- docstrings
_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")
#: RST grid-table rows and line blocks ("| text"), where a bar is markup
_TABLE_OR_LINE_BLOCK = re.compile(r"^\s*(\+[-=]|\|\s|\|$)")


def _plain_bars(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                lines: list[str]) -> None:
    """Read ``|S|``, ``|ycp|`` in a docstring as magnitudes, not RST substitutions.

    Docstrings are written for ``help()`` first; a bar outside a literal is an absolute value.
    """
    for i, line in enumerate(lines):
        if "|" not in line or _TABLE_OR_LINE_BLOCK.match(line):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if j % 2 else p.replace("|", "\\|") for j, p in enumerate(parts))


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("autodoc-process-docstring", _plain_bars)
    app.add_object_type("config-section", "config", objname="config section",
                        indextemplate="pair: %s; config section")
    app.add_directive("hddbench-config-reference", ConfigReference)
    app.add_directive("hddbench-cli-reference", CliReference)
    app.connect("missing-reference", _resolve_moved)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
