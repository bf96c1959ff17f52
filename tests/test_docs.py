"""The README, the project files and the docs' generated references (``make docs`` builds them).

The Sphinx build itself (warnings as errors, every internal link resolved) runs in CI as
``make docs``; these checks are the fast part a unit test can own.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "docs" / "_ext"))
pytest.importorskip("sphinx")  # the docs extension needs the dev extra

import hddbench_docs  # noqa: E402  (docs/_ext, not a package)


def _project_version() -> str:
    return re.search(r'^version = "([^"]+)"', (REPO / "pyproject.toml").read_text(), re.M)[1]


def test_readme_is_short_and_its_links_exist():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert len(local) >= 15  # the docs pages, LICENSE, CITATION.cff, CHANGELOG.md
    missing = [link for link in local if not (REPO / link).exists()]
    assert not missing, missing
    for command in ("make run", "make test"):  # the README's two set-up commands exist
        assert command in text
        assert re.search(rf"^{command.split()[1]}:", (REPO / "Makefile").read_text(), re.M)


def test_licence_citation_and_changelog_agree_with_pyproject():
    pyproject = (REPO / "pyproject.toml").read_text()
    assert 'license = { text = "BSD-3-Clause" }' in pyproject
    licence = (REPO / "LICENSE").read_text()
    assert licence.startswith("BSD 3-Clause License") and "hddbench developers" in licence
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "BSD-3-Clause"
    assert cff["version"] == _project_version()
    assert {"message", "title", "authors", "references"} <= set(cff)
    for ref in cff["references"]:
        assert ref["type"] and ref["title"] and ref["authors"], ref
    titles = " ".join(r["title"] for r in cff["references"])
    for work in ("Hard Disk Drive Benchmark", "Characteristic Ratio Assignment",
                 "Sampled-data H-infinity", "Magnetic-head positioning"):
        assert work in titles, work
    changelog = (REPO / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog
    assert f"## [{_project_version()}]" in changelog


def test_no_markdown_line_is_a_comment():
    """myst reads a line starting with % as a comment: a wrapped "%TP" would vanish."""
    for page in (REPO / "docs").rglob("*.md"):
        if "_build" in page.parts:
            continue
        lines = page.read_text().splitlines()
        assert not [i + 1 for i, line in enumerate(lines) if line.startswith("%")], page


def test_docs_pick_up_every_page():
    """Pages others add as docs/*.md are in the site without editing the index (a glob)."""
    index = (REPO / "docs" / "index.md").read_text()
    assert re.search(r"```\{toctree\}\n(?::[^\n]*\n)*:glob:\n(?::[^\n]*\n)*\n\*\n```", index)
    for folder in ("problems", "controllers"):  # listed in reading order, every page
        for page in (REPO / "docs" / folder).glob("*.md"):
            assert f"{folder}/{page.stem}\n" in index, page


def test_config_reference_covers_every_key_of_every_controller_kind():
    from hddbench.controllers.kinds import controller_kind, controller_kind_names

    rst = "\n".join(hddbench_docs.config_reference_rst())
    for kind in controller_kind_names():
        assert f"kind: {kind}" in rst, kind
        for name, field in controller_kind(kind).config_model.model_fields.items():
            assert f"``{field.alias or name}``" in rst, (kind, name)
    for key in ("plant", "disturbances", "controller", "simulation", "revolutions", "seeds"):
        assert f"* - ``{key}``" in rst, key


def test_cli_reference_covers_every_command_and_option():
    import typer

    from hddbench.cli import app

    rst = "\n".join(hddbench_docs.cli_reference_rst())
    group = typer.main.get_command(app)
    ctx = group.make_context("hddbench", [], resilient_parsing=True)
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        assert f"``hddbench {name}``" in rst, name
        for param in cmd.params:
            for opt in getattr(param, "opts", []):
                if opt.startswith("--"):
                    assert opt in rst, (name, opt)
