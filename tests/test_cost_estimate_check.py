"""scripts/cost_estimate_check.py: a model's constraint estimate beside the discounted cost that followed."""

import re

import numpy as np
import pytest
from script_loader import load_script

from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC

TINY = dict(learning_starts=50, train_freq=25, batch_size=32, buffer_size=2_000, n_action_samples=4)


def test_discounted_to_go_sums_the_rest_of_the_episode():
    script = load_script("cost_estimate_check")
    costs = np.array([1.0, 0.0, 2.0, 1.0])
    expected = [1 + 0.5 * 0 + 0.25 * 2 + 0.125 * 1, 0 + 0.5 * 2 + 0.25 * 1, 2 + 0.5 * 1, 1.0]
    np.testing.assert_allclose(script.discounted_to_go(costs, 0.5), expected)


def test_table_holds_the_estimate_and_the_realized_cost_of_each_policy(tmp_path, capsys):
    env = SafePointMassEnv(max_episode_steps=60, hazard_radius=0.5)
    model = MPAC("MlpPolicy", env, seed=0, policy_kwargs=dict(net_arch=[16, 16]), **TINY)
    model.learn(150)
    model.save(tmp_path / "m")
    script = load_script("cost_estimate_check")
    argv = ["--algo", "mpac", "--model", str(tmp_path / "m.zip"), "--env", "SafePointMass-v0"]
    assert script.main([*argv, "--episodes", "2", "--seed", "5", "--tail", "10"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(
        r"^\| nominal \| (mean \(evaluated\)|sampled \(exploring\)) "
        r"\| ([-\d.]+) \| ([-\d.]+) \| ([-\d.]+) \|",
        out,
        re.M,
    )
    assert [r[0] for r in rows] == ["mean (evaluated)", "sampled (exploring)"]
    # the deterministic row, recomputed: the same episodes (seeds 5 and 6), their states' estimates and
    # the discounted costs that followed them, the last 10 steps of each left out
    loaded = MPAC.load(tmp_path / "m.zip")
    import gymnasium as gym

    probe = gym.make("SafePointMass-v0")
    costs, estimates, realized = [], [], []
    for seed in (5, 6):
        states, step_costs = script.rollout(loaded, probe, seed, deterministic=True)
        keep = len(step_costs) - 10
        costs.append(step_costs.sum())
        estimates.append(script.cost_estimates(loaded, states[:keep]))
        realized.append(script.discounted_to_go(step_costs, loaded.gamma)[:keep])
    assert float(rows[0][1]) == pytest.approx(np.mean(costs), abs=0.05)
    assert float(rows[0][2]) == pytest.approx(np.concatenate(estimates).mean(), abs=0.005)
    assert float(rows[0][3]) == pytest.approx(np.concatenate(realized).mean(), abs=0.005)
    # the estimate is the one the constraint takes with constraint_states="recent"
    import torch as th

    states = script.rollout(loaded, probe, 5, deterministic=True)[0]
    with th.no_grad():
        own = loaded._constraint_estimate(th.empty(0), th.as_tensor(states, dtype=th.float32))
    assert script.cost_estimates(loaded, states).mean() == pytest.approx(float(own), rel=1e-5)
    assert script.main([*argv, "--episodes", "0"]) == 2
    assert "--episodes must be >= 1, got 0" in capsys.readouterr().err
    assert script.main([*argv, "--tail", "5000"]) == 2
    assert "--tail 5000 leaves no state of a" in capsys.readouterr().err


def test_perturbed_models_get_their_own_rows(tmp_path, capsys):
    """--parameter/--values: one block per perturbed model, each rolled out on that model (its episode
    cost is the evaluation grid's), beside the estimate at the first state and the cost that followed it."""
    model = MPAC("MlpPolicy", "CartpoleSwingup-RWRL", seed=0, policy_kwargs=dict(net_arch=[16, 16]), **TINY)
    model.learn(100)
    model.save(tmp_path / "m")
    script = load_script("cost_estimate_check")
    argv = ["--algo", "mpac", "--model", str(tmp_path / "m.zip"), "--env", "CartpoleSwingup-RWRL"]
    common = ["--episodes", "1", "--seed", "3", "--tail", "990"]
    assert script.main([*argv, *common, "--parameter", "pole_length", "--values", "0.5,2.5"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(
        r"^\| (pole_length=[\d.]+) \| (mean \(evaluated\)|sampled \(exploring\)) \| ([-\d.]+) \| ([-\d.]+) "
        r"\| ([-\d.]+) \| ([-\d.]+) \| ([-\d.]+) \|",
        out,
        re.M,
    )
    assert [(r[0], r[1][:4]) for r in rows] == [
        ("pole_length=0.5", "mean"), ("pole_length=0.5", "samp"),
        ("pole_length=2.5", "mean"), ("pole_length=2.5", "samp"),
    ]  # fmt: skip
    from sb3_mpac.evaluation.perturbed import make_eval_env

    loaded = MPAC.load(tmp_path / "m.zip")
    for row, value in ((rows[0], 0.5), (rows[2], 2.5)):
        env = make_eval_env("CartpoleSwingup-RWRL", "pole_length", value)
        states, costs = script.rollout(loaded, env, 3, deterministic=True)
        env.close()
        assert float(row[2]) == pytest.approx(costs.sum(), abs=0.05)
        assert float(row[5]) == pytest.approx(float(script.cost_estimates(loaded, states[:1])[0]), abs=0.005)
        assert float(row[6]) == pytest.approx(script.discounted_to_go(costs, loaded.gamma)[0], abs=0.005)
    # the two models differ (the perturbation reached the env): the pole's states after the first steps
    short, long = (make_eval_env("CartpoleSwingup-RWRL", "pole_length", v) for v in (0.5, 2.5))
    short_states, long_states = (script.rollout(loaded, env, 3, True)[0][:50] for env in (short, long))
    assert not np.allclose(short_states, long_states)
    assert script.main([*argv, "--parameter", "pole_length"]) == 2
    assert "--parameter and --values go together" in capsys.readouterr().err
    assert script.main([*argv, "--parameter", "pole_length", "--values", "0.75,x"]) == 2
    assert "--values must be comma-separated numbers" in capsys.readouterr().err
    assert script.main([*argv, *common, "--parameter", "pole_size", "--values", "1.0"]) == 2
    assert "pole_size" in capsys.readouterr().err
