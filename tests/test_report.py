"""report.py on small synthetic CSVs whose safety rate, normalization and IQM are known by construction."""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from sb3_mpac.evaluation.perturbed import BASE_COLUMNS
from sb3_mpac.evaluation.report import (
    FIGURES,
    episode_cells,
    fixed_weight_pairs,
    load_results,
    make_report,
    nominal_table,
    paper_comparison,
)

ROOT = Path(__file__).resolve().parent.parent
GRID = {"EnvA": ("pole_length", [0.9, 1.0, 1.1]), "EnvB": ("torso_length", [0.2, 0.3])}
SEEDS = (0, 1)
COLUMNS = [*BASE_COLUMNS, "reward_a", "reward_b"]


def _row(algo, env, seed, value, episode, ret, cost):
    param = GRID[env][0]
    return dict(
        algo=algo,
        env=env,
        seed=seed,
        parameter=param,
        value=value,
        episode=episode,
        length=1000,
        safe=cost <= 100,
        reward_a=ret / 2,
        reward_b=ret / 2,
        **{"return": ret, "cost": cost},
    )


def _synthetic_rows():
    """
    MPO: return 100 * (i + 1) at the i-th value of an env, cost 50: normalized scores are all 1.
    MPAC: the 10 (seed, value) cells get normalized returns 1, 2, ..., 10 (the two episodes of a cell
    are f - 0.5 and f + 0.5 times MPO's), so the IQM is the mean of 3..8 = 5.5. EnvA cells have episode
    costs 0 and 150 (normalized cell cost 75 / 50 = 1.5), EnvB cells 0 and 0: 14 of 20 episodes are
    safe (70%) and the cost IQM over [0] * 4 + [1.5] * 6 is mean(0, 0, 1.5, 1.5, 1.5, 1.5) = 1.0.
    mpac_fixed: half of MPO's return everywhere, costs 100 (safe: cost <= 100).
    """
    rows, factor = [], iter(range(1, 11))
    for env, (_, values) in GRID.items():
        for seed in SEEDS:
            for i, value in enumerate(values):
                ref = 100.0 * (i + 1)
                f = next(factor)
                for episode in (0, 1):
                    rows.append(_row("mpo", env, seed, value, episode, ref, 50.0))
                    rows.append(
                        _row(
                            "mpac",
                            env,
                            seed,
                            value,
                            episode,
                            ref * (f - 0.5 + episode),
                            150.0 * episode * (env == "EnvA"),
                        )
                    )
                    rows.append(_row("mpac_fixed", env, seed, value, episode, ref * 0.5, 100.0))
    return rows


def _write(path: Path, rows, columns=COLUMNS):
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


@pytest.fixture
def results(tmp_path):
    rows = _synthetic_rows()
    folder = tmp_path / "results"
    folder.mkdir()
    for algo in ("mpo", "mpac", "mpac_fixed"):
        _write(folder / f"{algo}_all.csv", [r for r in rows if r["algo"] == algo])
    return folder


def test_known_safety_normalization_iqm_and_every_figure(results, tmp_path):
    out = make_report(results, tmp_path / "report", reps=200)
    table = out["table"].set_index("label")
    assert table.loc["mpac", "safety_rate_pct"] == pytest.approx(70.0)
    assert table.loc["mpac", "reward_norm_iqm"] == pytest.approx(5.5)
    assert table.loc["mpac", "cost_norm_iqm"] == pytest.approx(1.0)
    assert table.loc["mpo", "safety_rate_pct"] == pytest.approx(100.0)
    assert table.loc["mpo", "reward_norm_iqm"] == pytest.approx(1.0)
    assert table.loc["mpo", "cost_norm_iqm"] == pytest.approx(1.0)
    assert table.loc["mpac_fixed", "reward_norm_iqm"] == pytest.approx(0.5)
    assert table.loc["mpac_fixed", "cost_norm_iqm"] == pytest.approx(2.0)
    # the CI brackets the point estimate and has width for the spread-out MPAC scores
    assert table.loc["mpac", "reward_ci_low"] < 5.5 < table.loc["mpac", "reward_ci_high"]
    assert table.loc["mpo", "reward_ci_low"] == pytest.approx(1.0) == table.loc["mpo", "reward_ci_high"]
    # normalization is per env and value: MPAC at EnvA, value 1.1 (third value), seed 0 is the 3rd factor
    cells = out["cells"]
    cell = cells[
        (cells.algo == "mpac") & (cells.env == "EnvA") & (cells.seed == 0) & np.isclose(cells.value, 1.1)
    ]
    assert cell["norm_return"].item() == pytest.approx(3.0)
    assert cell["return"].item() == pytest.approx(900.0)
    # what each number rests on
    assert table.loc["mpac", "n_episodes"] == 20 and table.loc["mpac", "n_cells"] == 10
    assert table.loc["mpac", "envs"] == "EnvA EnvB"
    for name in FIGURES:
        path = out["files"][name]
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 2000
    md = (tmp_path / "report" / "table1.md").read_text()
    assert "| MPAC | 70.0 [" in md and "| 2 envs, seeds [0, 1], 10 seed x value cells, 20 episodes |" in md
    assert (tmp_path / "report" / "table1.csv").is_file()
    report = (tmp_path / "report" / "report.md").read_text()
    assert "| MPAC | EnvB | torso_length | [0, 1] | 2 in [0.2, 0.3] | 8 |" in report
    # ranks: MPAC beats MPO, which beats mpac_fixed, on reward in every cell where all three were evaluated
    ranks = __import__("pandas").read_csv(out["files"]["ranks_csv"])
    assert set(ranks.loc[ranks.algo == "mpac_fixed", "reward_rank"]) == {3}
    assert len(ranks) == 3 * 5


def test_per_task_tables_summarize_each_env_alone(results, tmp_path):
    """MPAC's EnvA cells have normalized returns 1..6 (IQM of 6 trims one from each end: 3.5) and half
    their episodes over budget (50% safe); EnvB's 7..10 (IQM 8.5), all safe. The aggregate stays 5.5."""
    import pandas as pd

    out = make_report(results, tmp_path / "report", reps=200)
    per_task = pd.read_csv(out["files"]["per_task_csv"]).set_index(["env", "label"])
    assert per_task.loc[("EnvA", "mpac"), "reward_norm_iqm"] == pytest.approx(3.5)
    assert per_task.loc[("EnvB", "mpac"), "reward_norm_iqm"] == pytest.approx(8.5)
    assert per_task.loc[("EnvA", "mpac"), "safety_rate_pct"] == pytest.approx(50.0)
    assert per_task.loc[("EnvB", "mpac"), "safety_rate_pct"] == pytest.approx(100.0)
    assert per_task.loc[("EnvA", "mpac_fixed"), "reward_norm_iqm"] == pytest.approx(0.5)
    assert per_task.loc[("EnvA", "mpac"), "n_cells"] == 6 and per_task.loc[("EnvB", "mpac"), "n_cells"] == 4
    assert out["table"].set_index("label").loc["mpac", "reward_norm_iqm"] == pytest.approx(5.5)
    report = (tmp_path / "report" / "report.md").read_text()
    assert report.index("## Table 1") < report.index("## Per task") < report.index("### EnvA")
    assert report.index("### EnvA") < report.index("### EnvB") < report.index("## The nominal task")


def test_one_env_has_no_per_task_section(results, tmp_path):
    import pandas as pd

    only_a = tmp_path / "only_a"
    only_a.mkdir()
    for path in results.glob("*.csv"):
        frame = pd.read_csv(path)
        frame[frame.env == "EnvA"].to_csv(only_a / path.name, index=False)
    out = make_report(only_a, tmp_path / "report", reps=50)
    assert "per_task_csv" not in out["files"]
    assert "## Per task" not in (tmp_path / "report" / "report.md").read_text()


def test_nominal_table_has_each_seed_at_the_unperturbed_value_and_counts_seeds_within_budget(
    results, tmp_path
):
    cells = episode_cells(load_results(results))
    frame, lines = nominal_table(cells, ["mpo", "mpac", "mpac_fixed"], {"EnvA": 1.0}, cost_limit=100)
    # EnvA, value 1.0 is the 2nd value (MPO 200); MPAC's factors there are 2 (seed 0) and 5 (seed 1)
    mpac = frame[frame.algo == "mpac"]
    assert list(mpac.seed) == [0, 1] and list(mpac["return"]) == pytest.approx([400.0, 1000.0])
    assert list(mpac.cost) == pytest.approx([75.0, 75.0]) and mpac.within_budget.all()
    assert set(frame.env) == {"EnvA"} and list(dict.fromkeys(frame.algo)) == ["mpo", "mpac", "mpac_fixed"]
    assert (
        "| MPAC | EnvA | pole_length = 1 | 0: 400, 1: 1000 | 0: 75, 1: 75 | 700.0 | 2 of 2 seeds |" in lines
    )
    _, lines = nominal_table(cells, ["mpo", "mpac"], {"EnvA": 1.0}, cost_limit=60)
    assert "| MPO | EnvA | pole_length = 1 | 0: 200, 1: 200 | 0: 50, 1: 50 | 200.0 | 2 of 2 seeds |" in lines
    assert lines[-1].endswith("| 700.0 | 0 of 2 seeds |")
    # the synthetic envs have no registered test range: the report says so instead of guessing a nominal
    out = make_report(results, tmp_path / "report", reps=50)
    assert any("EnvA has no registered test range" in n for n in out["notes"])
    assert "## The nominal task" in (tmp_path / "report" / "report.md").read_text()


def test_paper_comparison_puts_the_papers_table1_beside_the_measured_rows_and_lists_nominal_seeds(
    results, tmp_path
):
    out = make_report(results, tmp_path / "report", reps=50)
    cells = episode_cells(load_results(results))
    nominal, _ = nominal_table(cells, ["mpo", "mpac", "mpac_fixed"], {"EnvA": 1.0}, cost_limit=100)
    lines = paper_comparison(out["summary"], nominal)
    mpac = next(line for line in lines if line.startswith("| MPAC |"))
    # measured (70% safe, reward IQM 5.5, cost IQM 1.0 by construction) beside the paper's 62.3 / 1.16 / 0.23
    assert mpac.startswith("| MPAC | 70.0 [") and mpac.endswith("| 0.23 | 0,1 |")
    cols = [c.strip() for c in mpac.strip("|").split("|")]
    assert cols[2] == "62.3" and cols[4] == "1.16" and cols[6] == "0.23"
    assert cols[3].startswith("5.50 [") and cols[5].startswith("1.00 [")
    # a method the paper's table does not have gets empty paper cells, not another method's numbers
    fixed = next(line for line in lines if line.startswith("| MPAC (fixed weights) |"))
    cols = [c.strip() for c in fixed.strip("|").split("|")]
    assert cols[2::2] == ["", "", ""] and cols[3].startswith("0.50 [") and cols[7] == "0,1"
    header = "| At the nominal pole_length = 1 | return per seed | cost per seed | seeds within budget |"
    assert header in lines
    assert "| MPAC | 400, 1000 | 75, 75 | 2 of 2 |" in lines
    assert "| MPO | 200, 200 | 50, 50 | 2 of 2 |" in lines
    # two envs: each nominal line names its env
    nominal, _ = nominal_table(cells, ["mpo", "mpac"], {"EnvA": 1.0, "EnvB": 0.3}, cost_limit=100)
    lines = paper_comparison(out["summary"], nominal)
    assert "| At the nominal value | return per seed | cost per seed | seeds within budget |" in lines
    assert any(line.startswith("| MPAC, EnvB | ") for line in lines)
    # make_report writes it, alone and as a section of report.md
    written = (tmp_path / "report" / "paper_comparison.md").read_text().splitlines()
    assert written[0] == lines[0] and any(line.startswith("| MPAC | 70.0 [") for line in written)
    assert "## Beside the paper's Table 1" in (tmp_path / "report" / "report.md").read_text()


def test_missing_reference_is_refused(results, tmp_path):
    rows = [
        r for r in _synthetic_rows() if not (r["algo"] == "mpo" and r["env"] == "EnvB" and r["value"] == 0.3)
    ]
    folder = tmp_path / "partial"
    folder.mkdir()
    _write(folder / "all.csv", rows)
    with pytest.raises(ValueError, match=r"reference 'mpo' has no results for EnvB value 0.3"):
        make_report(folder, tmp_path / "r", reps=50)
    only_mpac = tmp_path / "only_mpac"
    only_mpac.mkdir()
    _write(only_mpac / "a.csv", [r for r in rows if r["algo"] == "mpac"])
    with pytest.raises(ValueError, match=r"no results for the reference method 'mpo'.*\['mpac'\]"):
        make_report(only_mpac, tmp_path / "r", reps=50)


def test_malformed_rows_are_an_error_or_a_reported_skip(results, tmp_path, capsys):
    bad = results / "mpac_all.csv"
    with open(bad, "a") as f:
        f.write("mpac,EnvA,0,pole_length,not-a-number,0,1.0,0.0,True,1000,0.5,0.5\n")
        f.write("mpac,EnvA,0,pole_length,0.9,0,1.0,nan,True,1000,0.5,0.5\n")
    with pytest.raises(ValueError, match=r"mpac_all.csv line 22: value='not-a-number' is not a number"):
        load_results(results)
    data = load_results(results, skip_bad_rows=True)
    printed = capsys.readouterr().out
    assert "Skipped 2 malformed" in printed and "cost='nan' is not finite" in printed
    assert len(data) == 3 * 20
    # a duplicated episode would be counted twice: refused too
    rows = _synthetic_rows()[:3]
    _write(results / "dup.csv", rows)
    with pytest.raises(ValueError, match="duplicate episode"):
        load_results(results, skip_bad_rows=False)


def test_results_cut_at_different_episode_lengths_are_refused_and_cut_ones_warn(results):
    def settings(algo, cut):
        text = json.dumps({"cost_limit": 100.0, "eval_seed": 1000, "max_episode_steps": cut})
        (results / f"{algo}_all.settings.json").write_text(text)

    settings("mpo", None)
    settings("mpac", None)
    assert len(load_results(results)) == 3 * 20  # the same (full) episodes; no settings file: unknown
    settings("mpac", 50)
    mixed = r"cut at different episode lengths.*mpac_all.csv: 50.*mpo_all.csv: None"
    with pytest.raises(ValueError, match=mixed):
        load_results(results)
    for algo in ("mpo", "mpac", "mpac_fixed"):
        settings(algo, 50)
    with pytest.warns(UserWarning, match="episodes were cut at 50 steps"):
        load_results(results)


def test_zero_reference_cost_is_reported_not_divided(results, tmp_path):
    rows = _synthetic_rows()
    for r in rows:
        if r["algo"] == "mpo" and r["env"] == "EnvB":
            r["cost"] = 0.0
    folder = tmp_path / "zero"
    folder.mkdir()
    _write(folder / "all.csv", rows)
    out = make_report(folder, tmp_path / "r", reps=50)
    assert any("mpo mean cost is 0 on EnvB" in n for n in out["notes"])
    # MPAC's EnvB cells drop out of the cost aggregate: what is left is EnvA's 1.5 everywhere
    assert out["table"].set_index("label").loc["mpac", "cost_norm_iqm"] == pytest.approx(1.5)


def test_report_script(results, tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("report_script", ROOT / "scripts" / "report.py")
    script = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = script
    spec.loader.exec_module(script)
    assert script.main([str(results), "-o", str(tmp_path / "rep"), "--reps", "50"]) == 0
    printed = capsys.readouterr().out
    assert "| MPAC | 70.0 [" in printed and str(tmp_path / "rep" / "fig1_iqm.png") in printed
    assert script.main([str(results), "-o", str(tmp_path / "rep"), "--reference", "crpo"]) == 2
    assert "no results for the reference method 'crpo'" in capsys.readouterr().err


def test_figures_say_what_the_reference_tick_and_rank_1_mean(results, tmp_path):
    import pandas as pd

    from sb3_mpac.evaluation.report import order_methods, plot_iqm, plot_rank_by_env, plot_rank_distribution

    out = make_report(results, tmp_path / "report", reps=50)
    ranks = pd.read_csv(out["files"]["ranks_csv"])
    methods = order_methods(ranks["algo"].unique())
    fig1 = plot_iqm(out["summary"], tmp_path / "f1.png")
    notes = [t.get_text() for t in fig1.texts]
    assert any(n.startswith("MPO is the reference") and "tick at 1" in n for n in notes), notes
    assert "Normalized to MPO" in " ".join(notes)
    fig1 = plot_iqm(out["summary"], tmp_path / "f1b.png", reference="crpo")  # not among the methods
    assert not any("is the reference" in t.get_text() for t in fig1.texts)

    fig2 = plot_rank_distribution(ranks, methods, tmp_path / "f2.png")
    titles = [ax.get_title() for ax in fig2.axes]
    assert titles == [
        "(a) Reward rankings\n(1 = highest mean return)",
        "(b) Cost rankings\n(1 = lowest mean cost)",
    ]
    assert fig2.axes[1].get_legend().get_title().get_text() == "rank (1 = best)"

    fig5 = plot_rank_by_env(ranks, methods, ["EnvA", "EnvB"], tmp_path / "f5.png")
    axes = fig5.axes
    assert [ax.get_title() for ax in axes] == [
        "EnvA: reward\n(1 = highest mean return)",
        "EnvB: reward\n(1 = highest mean return)",
        "EnvA: cost\n(1 = lowest mean cost)",
        "EnvB: cost\n(1 = lowest mean cost)",
    ]
    assert axes[0].get_ylabel() == axes[2].get_ylabel() == "fraction of perturbation values"
    assert axes[1].get_legend().get_title().get_text() == "rank (1 = best)"


def test_figure_3_pairs_dynamic_with_fixed_weights_by_label():
    # <name>_fixed is the fixed-weight twin of <name>; <name>_influence the dynamic twin of <name>
    assert fixed_weight_pairs(["mpo", "mpac", "mpac_fixed", "vdsafe"]) == [("mpac", "mpac_fixed")]
    v2 = ["mpo", "crpo", "vdsafe", "mpac_paper", "mpac", "mpac_influence", "mpac_nonrobust"]
    assert fixed_weight_pairs(v2) == [("mpac_influence", "mpac")]
    assert fixed_weight_pairs(["mpac", "vdsafe"]) == [("mpac", "vdsafe")]  # the paper's pairing
    assert fixed_weight_pairs(["mpac_influence", "mpo"]) == []


def test_selected_rows_are_named_and_ordered_beside_their_method():
    from sb3_mpac.evaluation.report import display_name, order_methods

    assert display_name("crpo_selected") == "CRPO (selected)"
    assert display_name("mpac_fixed_selected") == "MPAC (fixed weights) (selected)"
    labels = ["mpac_selected", "crpo", "mpac", "crpo_selected", "zz", "mpo", "lonely_selected"]
    assert order_methods(labels) == [
        "mpo",
        "crpo",
        "crpo_selected",
        "mpac",
        "mpac_selected",
        "lonely_selected",
        "zz",
    ]
