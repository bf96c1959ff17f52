"""The examples in the public API's docstrings run (numpydoc ``Examples`` as tests)."""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODULES = ["hddbench.api", "hddbench.controllers.interop", "hddbench.core.controller"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, monkeypatch):
    monkeypatch.chdir(REPO)  # examples name configs/ relative to the repository
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_every_public_name_has_a_numpydoc_docstring():
    import hddbench
    from hddbench import api
    from hddbench.controllers import interop
    from hddbench.problems.nss_tf import figures

    names = [getattr(hddbench, n) for n in hddbench.__all__ if n != "__version__"]
    names += [getattr(m, n) for m in (api, figures, interop) for n in m.__all__]
    for obj in names:
        doc = getattr(obj, "__doc__", None) or ""
        assert doc.strip(), obj
        if callable(obj) and not isinstance(obj, type) and getattr(obj, "__code__", None):
            args = [a for a in obj.__code__.co_varnames[: obj.__code__.co_argcount] if a != "self"]
            if len(args) > 1:
                assert "Parameters\n" in doc, f"{obj.__qualname__}: no Parameters section"
