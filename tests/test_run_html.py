"""``Run._repr_html_``: the notebook view leads with stability and shows the run's own numbers."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

import hddbench
from hddbench.cells import cell


class _Text(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.text: list[str] = []
        self.cells: list[str] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        if tag in ("td", "th"):
            self._in_cell = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._in_cell = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_cell:
            self.cells[-1] += data


def _parse(html: str) -> _Text:
    p = _Text()
    p.feed(html)
    p.close()
    return p


@pytest.fixture(scope="module")
def cra_run():
    # CRA-PID k = 1.25 is unstable on m05 at +10 % loop gain (README / docs studies)
    return hddbench.run("configs/experiments/cra-k1.25.yaml", revolutions=20, cases="m05",
                        analyse=False)


@pytest.fixture(autouse=True)
def _repo(monkeypatch):
    from pathlib import Path

    monkeypatch.chdir(Path(__file__).resolve().parents[1])


def test_unstable_case_leads_and_is_labelled(cra_run):
    html = cra_run._repr_html_()
    page = _parse(html)
    text = "".join(page.text)
    unstable = cra_run.summary["unstable_cases"]
    assert unstable == ["m05 k+10%"]
    lead = "1/3 cases UNSTABLE (mean and worst are over the 2 stable cases): m05 k+10%"
    assert text.index(lead) < text.index("worst case")  # stability comes before the table
    rows = page.cells[page.cells.index("case"):]  # the per-case table: label, stable, figures
    assert rows[rows.index("m05 k+10%") + 1] == "UNSTABLE"
    assert rows[rows.index("m05 k+0%") + 1] == "yes"
    assert rows[rows.index("m05 k-10%") + 1] == "yes"


def test_summary_values_are_the_runs(cra_run):
    page = _parse(cra_run._repr_html_())
    s = cra_run.summary
    mean_row = page.cells[page.cells.index("mean"):][:6]
    assert mean_row[1] == cell(s["mean"]["nrpe_3sigma"], 3)
    assert float(mean_row[1]) == pytest.approx(s["mean"]["nrpe_3sigma"], abs=5e-4)
    worst_case = page.cells[page.cells.index("worst case"):][:2]
    assert worst_case[1] == s["worst_case"]["nrpe_3sigma"]


def test_folder_is_shown_after_save(cra_run, tmp_path):
    assert cra_run.folder is None
    assert "not saved" in cra_run._repr_html_()
    out = cra_run.save(tmp_path / "run", report=False)
    assert cra_run.folder == out and (out / "metrics.json").is_file()
    html = cra_run._repr_html_()
    assert str(out) in "".join(_parse(html).text) and "not saved" not in html


def test_text_is_escaped(cra_run):
    from hddbench.run_html import run_html

    html = run_html(cra_run.metrics, "<b>x</b> & y", [("nrpe_3sigma", "NRPE <3σ>")],
                    lambda v: cell(v, 3), None)
    assert "<b>x</b>" not in html and "&lt;b&gt;x&lt;/b&gt; &amp; y" in html
    assert "NRPE &lt;3σ&gt;" in html
