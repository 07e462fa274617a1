"""scripts/inspect_influence.py: a saved model's influence table at its own or another policy's states."""

import re

import numpy as np
from script_loader import load_script

from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC, MPO

TINY = dict(learning_starts=50, train_freq=25, batch_size=32, buffer_size=2_000, n_action_samples=4)


def saved(tmp_path, cls, name, **kwargs):
    model = cls(
        "MlpPolicy", SafePointMassEnv(), seed=0, policy_kwargs=dict(net_arch=[16, 16]), **TINY, **kwargs
    )
    model.learn(100)
    model.save(tmp_path / name)
    return model, str(tmp_path / f"{name}.zip")


def rows(out):
    pattern = r"^\| (\w+) \| ([\d.]+) \[([\d.]+), ([\d.]+)\] \| ([\d.e-]+) \|"
    return {m[0]: m[1:] for m in re.findall(pattern, out, re.M)}


def test_table_is_the_models_component_influence_at_its_episode(tmp_path, capsys):
    model, path = saved(tmp_path, MPAC, "mpac")
    script = load_script("inspect_influence")
    argv = ["--algo", "mpac", "--model", path, "--env", "SafePointMass-v0", "-n", "30", "--seed", "3"]
    assert script.main(argv) == 0
    out = capsys.readouterr().out
    assert "at its own 30 states" in out
    table = rows(out)
    assert list(table) == model.component_names == ["goal", "effort"]
    episode = script.episode_states(model, "SafePointMass-v0", 30, 3)
    parts = model.component_influence(episode["states"])
    for i, name in enumerate(model.component_names):
        mean, low, high, grad = (float(v) for v in table[name])
        assert mean == round(float(parts["phi"][:, i].mean()), 3) and low <= mean <= high
        assert np.isclose(grad, parts["grad_norm"][:, i].mean(), rtol=1e-3, atol=1e-4)
    sums = episode["vector_return"]
    assert f"| {sums[0]:.1f} |" in out.splitlines()[-2]


def test_states_of_another_policy_and_bad_input(tmp_path, capsys):
    _, mpac = saved(tmp_path, MPAC, "mpac")
    _, mpo = saved(tmp_path, MPO, "mpo")
    script = load_script("inspect_influence")
    argv = ["--algo", "mpac", "--model", mpac, "--env", "SafePointMass-v0", "-n", "20"]
    assert script.main([*argv, "--states-algo", "mpo", "--states-model", mpo]) == 0
    assert f"mpo {mpo}'s" in capsys.readouterr().out
    assert script.main([*argv, "--states-model", mpo]) == 2
    assert "go together" in capsys.readouterr().err
    assert script.main([*argv[:3], str(tmp_path / "missing.zip"), *argv[4:]]) == 2
    assert "no such model file" in capsys.readouterr().err
    assert script.main(["--algo", "mpo", "--model", mpac, "--env", "SafePointMass-v0"]) == 2
    assert "load it with MPAC.load" in capsys.readouterr().err


def test_e_step_table_rows_and_a_head_agrees_with_itself(tmp_path, capsys):
    model, path = saved(tmp_path, MPAC, "mpac")
    script = load_script("inspect_influence")
    argv = ["--algo", "mpac", "--model", path, "--env", "SafePointMass-v0", "-n", "30", "--e-step"]
    assert script.main(argv) == 0
    out = capsys.readouterr().out
    lines = {line.split(" | ")[0].lstrip("| "): line for line in out.splitlines() if line.startswith("| ")}
    for name in ("goal", "effort", "composite (Eq. 11)", "per-component mixture"):
        assert name in lines, name
    # each head's shift has cosine +1.00 with itself (first column: goal, second: effort)
    assert lines["goal"].rstrip(" |").split(" | ")[3] == "+1.00"
    assert lines["effort"].rstrip(" |").split(" | ")[4] == "+1.00"
    shift = float(lines["composite (Eq. 11)"].split(" | ")[2])
    assert 0 < shift < 1  # a KL-bounded step of a policy with std ~0.3


def test_e_step_table_shows_the_cost_and_the_models_own_policy_step(tmp_path, capsys):
    script = load_script("inspect_influence")

    def table(name, **kwargs):
        _, path = saved(tmp_path, MPAC, name, **kwargs)
        argv = ["--algo", "mpac", "--model", path, "--env", "SafePointMass-v0", "-n", "30", "--e-step"]
        assert script.main(argv) == 0
        out = capsys.readouterr().out
        lines = out.splitlines()
        return {line.split(" | ")[0].lstrip("| "): line.rstrip(" |").split(" | ") for line in lines}

    free = table("free", safety=None)
    # the cost's own E-step agrees with itself (the last column: cos with cost)
    assert free["cost (-Q_c)"][-1] == "+1.00"
    # unconstrained with the composite E-step, the model's own step is the composite's
    own = next(cells for name, cells in free.items() if name.startswith("the model's policy step (composite"))
    assert "unconstrained" in own[0]
    assert own[2:] == free["composite (Eq. 11)"][2:]
    lagrangian = table("lagrangian", safety="lagrangian", e_step="per_component")
    assert any("lambda" in name and "the cost's share" in name for name in lagrangian)
    penalty = table("penalty", safety="lagrangian", e_step="per_component", cost_e_step="penalty")
    assert any("per-component penalty" in name for name in penalty)
    crpo = table("crpo", safety="crpo")
    assert any(re.search(r"CRPO: (cost|reward) mode, estimate [-\d.e]+ vs budget", name) for name in crpo)


def test_mixture_bounds_add_rows_and_the_models_own_bounds_reproduce_its_row(tmp_path, capsys):
    script = load_script("inspect_influence")
    _, path = saved(tmp_path, MPAC, "mpac", e_step="per_component", component_kl_epsilons=[0.1, 0.01])
    argv = ["--algo", "mpac", "--model", path, "--env", "SafePointMass-v0", "-n", "30", "--e-step"]
    bounds = ["--mixture-bounds", "[0.1, 0.01]", "--mixture-bounds", "{goal: 1.0, '*': 0.001}"]
    assert script.main([*argv, *bounds]) == 0
    out = capsys.readouterr().out
    mixtures = [line for line in out.splitlines() if line.startswith("| per-component mixture (KL bounds")]
    # the model's own row, the same bounds again (identical cells) and the new bounds
    assert [line.split(" | ")[0] for line in mixtures] == [
        "| per-component mixture (KL bounds 0.1, 0.01)",
        "| per-component mixture (KL bounds 0.1, 0.01)",
        "| per-component mixture (KL bounds 1, 0.001)",
    ]
    assert mixtures[0] == mixtures[1] and mixtures[2] != mixtures[0]
    # a larger bound on the goal moves the mean further along the goal head's own shift
    goal_cos = [float(line.split(" | ")[3]) for line in mixtures]
    assert goal_cos[2] > goal_cos[0]
    # bad bounds are named, with what is valid, before the episode runs
    assert script.main([*argv, "--mixture-bounds", "{speed: 0.1}"]) == 2
    assert "'speed'" in capsys.readouterr().err
    assert script.main([*argv, "--mixture-bounds", "0.1"]) == 2
    assert "must be a list" in capsys.readouterr().err
    assert script.main([*argv[:-1], "--mixture-bounds", "[0.1, 0.1]"]) == 2
    assert "give --e-step too" in capsys.readouterr().err


def test_lambda_response_rows_and_the_hinge_leaves_a_step_within_the_budget(tmp_path, capsys):
    """``--lambda-response``: one row per mode and lambda; lambda 0 is the same step under both modes;
    with a budget no sampled action's cost value reaches, the hinge's step is lambda 0's at every lambda,
    while the penalty's moves towards the cost's own step as lambda grows."""
    script = load_script("inspect_influence")
    kwargs = dict(safety="lagrangian", e_step="per_component", cost_e_step="penalty", cost_limit=1e6)
    _, path = saved(tmp_path, MPAC, "lagrangian", **kwargs)
    argv = ["--algo", "mpac", "--model", path, "--env", "SafePointMass-v0", "-n", "30", "--lambda-response"]
    assert script.main([*argv, "--lambdas", "0", "1", "100"]) == 0
    out = capsys.readouterr().out
    rows = {
        tuple(cells[:2]): cells[2:]
        for line in out.splitlines()
        if line.startswith("| penalty |") or line.startswith("| hinge |")
        for cells in [line.strip("| ").split(" | ")]
    }
    assert sorted(rows) == sorted((mode, lam) for mode in ("penalty", "hinge") for lam in ("0", "1", "100"))
    assert "0% of the sampled actions over it" in out
    assert rows["penalty", "0"] == rows["hinge", "0"] == rows["hinge", "1"] == rows["hinge", "100"]
    cos = [float(rows["penalty", lam][2]) for lam in ("0", "1", "100")]
    assert cos[2] > cos[0]  # (the model samples 4 actions: the cosines are coarse)
    assert rows["penalty", "100"] != rows["penalty", "0"]
    # bad input is named before the episode runs
    assert script.main([*argv, "--lambdas", "-1"]) == 2
    assert "--lambdas must be finite numbers >= 0, got [-1.0]" in capsys.readouterr().err
    _, crpo = saved(tmp_path, MPAC, "crpo", safety="crpo")
    assert (
        script.main(["--algo", "mpac", "--model", crpo, "--env", "SafePointMass-v0", "--lambda-response"])
        == 2
    )
    assert "need 'per_component', 'lagrangian'" in capsys.readouterr().err
