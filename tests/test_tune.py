"""hddbench tune: the search on planted problems, its constraints, bad input, the real loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.config import load_controller_file, load_experiment
from hddbench.errors import ConfigError
from hddbench.tasks.tune import SearchSpace, parse_constraint, parse_objective, parse_vary, tune
from hddbench.tasks.tune.evaluate import Evaluator
from hddbench.tasks.tune.search import TuneInfeasible
from hddbench.tasks.tune.space import controller_data

EXPERIMENTS = Path(__file__).resolve().parents[1] / "configs" / "experiments"
runner = CliRunner()


@pytest.fixture(scope="module")
def cra_cfg():
    return load_experiment(EXPERIMENTS / "cra-k1.yaml")


class Planted(Evaluator):
    """A test problem with a planted minimum at tau = 2e-3, k = 1.1 (no design, no loops).

    ``nrpe_3sigma`` = 8 + (log10(tau / 2e-3))^2 + 4 (k - 1.1)^2 on 3 "cases" (offsets 0, 0.1,
    0.2); ``gain_margin_db`` = 10 k (per case), so ``gain_margin_db>=X`` bounds k from below.
    """

    calls = 0

    def per_case(self, values):
        Planted.calls += 1
        tau, k = values["controller.tau"], values["controller.k"]
        f = 8.0 + np.log10(tau / 2e-3) ** 2 + 4.0 * (k - 1.1) ** 2
        return (
            {"nrpe_3sigma": [f, f + 0.1, f + 0.2], "gain_margin_db": [10 * k] * 3},
            0.9,
            3,
            3,
        )


def _space(cfg, *vary):
    data = controller_data(cfg)
    return SearchSpace(data, tuple(parse_vary(v, data) for v in vary))


def _planted(cfg, constraints=(), **kw):
    space = _space(cfg, "controller.tau=5e-4:8e-3:log", "controller.k=0.8:1.5")
    return tune(cfg, space, parse_objective("nrpe_3sigma:mean"),
                [parse_constraint(c) for c in constraints], verify=False, evaluator=Planted,
                **kw)


def test_finds_the_planted_minimum(cra_cfg):
    res = _planted(cra_cfg, budget=400, seed=1)
    best = min((e for e in res.evaluations if e.feasible), key=lambda e: e.figure)
    assert best.values["controller.tau"] == pytest.approx(2e-3, rel=0.03)
    assert best.values["controller.k"] == pytest.approx(1.1, abs=0.01)
    assert best.figure == pytest.approx(8.1, abs=2e-3)  # the mean of f + (0, 0.1, 0.2)
    assert len(res.evaluations) <= 400
    assert res.controller["tau"] == best.values["controller.tau"]


def test_a_binding_constraint_is_respected(cra_cfg):
    """gain_margin_db:worst >= 12 means k >= 1.2: the optimum moves onto the boundary."""
    res = _planted(cra_cfg, ["gain_margin_db:worst>=12"], budget=400, seed=2)
    feasible = [e for e in res.evaluations if e.feasible]
    assert all(e.values["controller.k"] >= 1.2 - 1e-12 for e in feasible)
    best = min(feasible, key=lambda e: e.figure)
    assert best.values["controller.k"] == pytest.approx(1.2, abs=0.01)
    assert best.values["controller.tau"] == pytest.approx(2e-3, rel=0.05)


def test_same_seed_same_search(cra_cfg):
    a = _planted(cra_cfg, budget=60, seed=7)
    b = _planted(cra_cfg, budget=60, seed=7)
    assert [e.values for e in a.evaluations] == [e.values for e in b.evaluations]
    c = _planted(cra_cfg, budget=60, seed=8)
    assert [e.values for e in a.evaluations] != [e.values for e in c.evaluations]


def test_infeasible_search_names_the_best_violation(cra_cfg):
    with pytest.raises(TuneInfeasible) as err:
        _planted(cra_cfg, ["gain_margin_db:worst>=20"], budget=60, seed=0)
    msg = str(err.value)
    assert err.value.exit_code == 1
    assert "no candidate met the constraints" in msg
    # k <= 1.5 gives at most 15 dB: the least violating misses by about 5 dB
    assert "gain_margin_db:worst>=20 missed by 5" in msg
    assert err.value.trace


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--vary", "controller.tua=1e-3:3e-3"], "did you mean 'controller.tau'"),
        (["--vary", "controller.alpha.7=1:2"], "did you mean 'controller.alpha."),
        (["--vary", "controller.tau=3e-3:1e-3"], "LO must be < HI"),
        (["--vary", "controller.tau=1e-3:1e-3"], "LO must be < HI"),
        (["--vary", "controller.scaling=1:2"], "is not a number"),
        (["--vary", "controller.notch=0:1"], "is not a number"),
        (["--vary", "controller.tau=-1:1:log"], "needs LO > 0"),
        (["--vary", "controller.tau=1e-3..3e-3"], "is not KEY=LO:HI"),
        (["--vary", "controller.tau=1e-3:3e-3", "--objective", "nrpe"], "unknown metric 'nrpe'"),
        (["--vary", "controller.tau=1e-3:3e-3", "--objective", "nrpe_3sigma:best"],
         "unknown aggregate 'best'"),
        (["--vary", "controller.tau=1e-3:3e-3", "--constraint", "gain_margin:worst>=3"],
         "unknown metric 'gain_margin'"),
        (["--vary", "controller.tau=1e-3:3e-3", "--constraint", "gain_margin_db>3"],
         "is not METRIC"),
        ([], "give at least one --vary"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, expected, tmp_path):
    res = runner.invoke(app, ["tune", str(EXPERIMENTS / "cra-k1.yaml"), *args,
                              "--out", str(tmp_path / "t")])
    assert res.exit_code == 2, res.output
    assert expected in res.output
    assert len(res.output.strip().splitlines()) == 1, res.output
    assert not (tmp_path / "t").exists()



def test_experiments_the_predictor_has_no_model_of_are_refused(tmp_path):
    """tune searches on the predictor: another problem or replayed disturbances, exit 2."""
    replay = tmp_path / "replay.yaml"
    replay.write_text("name: r\nplant: nss-v1\ndisturbances: {replay: rec.npz}\n"
                      f"controller: {EXPERIMENTS.parent / 'controllers' / 'cra-pid-k1.yaml'}\n")
    for exp, expected in [(EXPERIMENTS / "ieej-ds-example.yaml", "unknown key 'controller.tau'"),
                          (replay, "tune needs a generated disturbance set")]:
        res = runner.invoke(app, ["tune", str(exp), "--vary", "controller.tau=1e-3:3e-3",
                                  "--out", str(tmp_path / "t")])
        assert res.exit_code == 2, res.output
        assert expected in res.output and len(res.output.strip().splitlines()) == 1, res.output
        assert not (tmp_path / "t").exists()

def test_parse_vary_kinds(cra_cfg):
    data = controller_data(cra_cfg)
    p = parse_vary("alpha.1=2:8", data)  # the controller. prefix is optional
    assert (p.key, p.lo, p.hi, p.log) == ("controller.alpha.1", 2.0, 8.0, False)
    space = SearchSpace(data, (p,))
    cfg = space.config({p.key: 5.0})
    assert cfg["alpha"] == [1.2, 5.0, 6.0] and data["alpha"] == [1.2, 6.0, 6.0]
    with pytest.raises(ConfigError):
        parse_vary("controller.k=0:2:log", data)


@pytest.mark.slow
def test_tune_the_cra_pid_end_to_end(tmp_path):
    """Real search (predictor, margins), verification by simulation, the run folder."""
    out = tmp_path / "tuned"
    res = runner.invoke(app, [
        "tune", str(EXPERIMENTS / "ci" / "cra-pid-k1.25.yaml"),
        "--vary", "controller.k=1.0:1.3", "--vary", "controller.tau=0.0012:0.0024:log",
        "--objective", "nrpe_3sigma:mean", "--constraint", "gain_margin_db:worst>=4",
        "--budget", "40", "--candidates", "2", "--out", str(out), "--no-report",
    ])
    assert res.exit_code == 0, res.output
    assert "eval/s" in res.output
    for name in ("controller.yaml", "trace.csv", "trace.png", "tradeoff.png", "tune.json",
                 "metrics.json",
                 "run.json", "config.yaml", "design.json"):
        assert (out / name).exists(), name
    info = json.loads((out / "tune.json").read_text())
    assert info["evaluations"] <= 40 and info["evaluations_per_s"] > 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["summary"]["stable_cases"] == 30
    assert metrics["summary"]["worst"]["gain_margin_db"] >= 4.0
    spec = load_controller_file(out / "controller.yaml")  # usable as is
    assert spec.kind == "cra-pid" and spec.config.name.endswith("-tuned")
    win = info["winner"]["values"]
    assert spec.config.k == pytest.approx(win["controller.k"])


@pytest.mark.slow
def test_tune_reports_an_infeasible_search(tmp_path):
    out = tmp_path / "none"
    res = runner.invoke(app, [
        "tune", str(EXPERIMENTS / "ci" / "cra-pid-k1.25.yaml"),
        "--vary", "controller.k=1.0:1.3", "--constraint", "phase_margin_deg:worst>=89",
        "--budget", "12", "--out", str(out),
    ])
    assert res.exit_code == 1, res.output
    assert "no candidate met the constraints in" in res.output
    assert "phase_margin_deg:worst>=89 missed by" in res.output
    assert (out / "trace.csv").exists() and (out / "tradeoff.png").exists()
    assert not (out / "metrics.json").exists()


def _predicted_with_margins(name):
    import warnings

    from hddbench.core.loop import close_loop
    from hddbench.problems.nss_tf.predict import predict_experiment
    from hddbench.problems.nss_tf.run import design_controller
    from hddbench.tasks.tune.evaluate import loop_margins

    cfg = load_experiment(EXPERIMENTS / name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = design_controller(cfg.controller, cfg.plants)
    Ts = cfg.plants.timing.sample_time
    loops = [close_loop(p, ctrl, cfg.plants.timing, 8) for p in cfg.plants]
    pred = predict_experiment(cfg, loops=loops).metrics
    margins = [loop_margins(lp, Ts) for lp in loops if lp.stable]
    return pred, margins


@pytest.mark.slow
def test_tuned_designs_meet_their_targets():
    """The configs under configs/*/tuned/ keep the README's claims (predicted, 5 seeds)."""
    demo, _ = _predicted_with_margins("nss-v1-demo.yaml")
    pid, m = _predicted_with_margins("tuned/pid-notch.yaml")
    assert pid["summary"]["stable_cases"] == 30
    assert min(x["gain_margin_db"] for x in m) >= 3.0
    assert min(x["phase_margin_deg"] for x in m) >= 30.0
    assert pid["summary"]["mean"]["nrpe_3sigma"] < min(8.30, demo["summary"]["mean"]["nrpe_3sigma"])
    assert pid["summary"]["worst"]["nrpe_3sigma"] < 9.35
    k125, _ = _predicted_with_margins("cra-k1.25.yaml")
    cra, _ = _predicted_with_margins("tuned/cra-pid.yaml")
    assert k125["summary"]["stable_cases"] == 26 and cra["summary"]["stable_cases"] == 30
    assert cra["summary"]["mean"]["nrpe_3sigma"] <= k125["summary"]["mean"]["nrpe_3sigma"]
    sd, m = _predicted_with_margins("tuned/sdhinf-uniform-2.yaml")
    assert sd["summary"]["stable_cases"] == 30
    assert min(x["gain_margin_db"] for x in m) >= 5.0
    assert min(x["phase_margin_deg"] for x in m) >= 30.0


@pytest.mark.parametrize("budget", [7, 20, 31])
def test_the_budget_is_honoured_exactly(cra_cfg, budget):
    """--budget N predicts exactly N candidates: below one population (2 x 5 = 10 members), at
    two generations and in the middle of a generation (the earlier search ran 30 for 20)."""
    before = Planted.calls
    res = _planted(cra_cfg, budget=budget, seed=3)
    assert len(res.evaluations) == budget
    assert Planted.calls - before == budget
    assert [e.index for e in res.evaluations] == list(range(budget))
