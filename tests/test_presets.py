"""The baselines are MPAC configurations; each learns on the toy env and on CartpoleSwingup-RWRL."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_mpac
from sb3_mpac import CRPO, MPAC, MPO, RAMU, VDSafe
from sb3_mpac.common.arguments import per_component
from sb3_mpac.envs.toy import SafePointMassEnv

ALGOS = [MPAC, MPO, CRPO, VDSafe, RAMU]
TINY = dict(
    learning_starts=50,
    train_freq=50,
    batch_size=32,
    buffer_size=1_000,
    n_action_samples=4,
    n_perturbations=3,
    policy_kwargs=dict(net_arch=[16, 16]),
)


def params(model):
    return th.cat([p.detach().flatten() for p in model.policy.state_dict().values()])


def test_configurations():
    env = SafePointMassEnv()
    expected = {
        MPAC: dict(use_vector_reward=True, robust=True, safety="crpo", weighting="influence", heads=3),
        MPO: dict(use_vector_reward=False, robust=False, safety=None, weighting="influence", heads=2),
        CRPO: dict(use_vector_reward=False, robust=False, safety="crpo", weighting="influence", heads=2),
        VDSafe: dict(use_vector_reward=True, robust=False, safety="crpo", weighting="fixed", heads=3),
        RAMU: dict(use_vector_reward=False, robust=True, safety="crpo", weighting="influence", heads=2),
    }
    for cls, config in expected.items():
        model = cls("MlpPolicy", env, **TINY)
        heads = config.pop("heads")
        assert {key: getattr(model, key) for key in config} == config, cls.__name__
        assert model.critic.n_heads == heads
    assert MPO("MlpPolicy", env, **TINY).component_risks == ["expectation"]
    assert VDSafe("MlpPolicy", env, **TINY).component_risks == ["expectation", "expectation"]
    assert th.allclose(VDSafe("MlpPolicy", env, **TINY)._fixed_phi, th.tensor([0.5, 0.5]))
    ramu = RAMU("MlpPolicy", env, **TINY)
    assert ramu.component_risks == ["wang_0.75"] and ramu.cost_risk == "wang_0.75"
    # Defaults stay overridable
    assert MPO("MlpPolicy", env, safety="lagrangian", **TINY).safety == "lagrangian"
    assert set(sb3_mpac.__all__) >= {"MPAC", "MPO", "CRPO", "VDSafe", "RAMU"}


@pytest.mark.parametrize("cls", ALGOS)
def test_learns_on_toy_env_and_same_seed_same_result(cls):
    results = []
    for _ in range(2):
        model = cls("MlpPolicy", SafePointMassEnv(), seed=7, **TINY)
        before = params(model)
        model.learn(200)
        results.append(params(model))
        assert model._n_updates == 150 and th.all(th.isfinite(results[-1]))
        assert not th.equal(before, results[-1])
    assert th.equal(results[0], results[1])


@pytest.mark.parametrize("cls", ALGOS)
def test_learns_on_cartpole_swingup_rwrl(cls):
    env = gym.make("CartpoleSwingup-RWRL")
    model = cls("MlpPolicy", env, seed=1, **TINY)
    before = params(model)
    model.learn(150)
    after = params(model)
    assert model._n_updates == 100 and th.all(th.isfinite(after)) and not th.equal(before, after)
    expected_heads = 4 if cls in (MPAC, VDSafe) else 2  # 3 Appendix G components + cost, or scalar + cost
    assert model.critic.n_heads == expected_heads
    if cls is MPAC:
        assert model.component_risks == ["cvar_0.5", "cvar_0.3", "cvar_0.1"]  # the env's Appendix G levels
        # Stored costs are the slider_pos flags of the next states: 1 exactly where |x'| >= 2c = 0.6
        buffer = model.replay_buffer
        cart_next = buffer.next_observations[:150, 0, 0]
        assert np.array_equal(buffer.costs[:150, 0], (np.abs(cart_next) >= 0.6).astype(np.float32))
        assert model.replay_buffer.vector_rewards[:150].std() > 0


def test_rwrl_same_seed_same_result():
    results = [params(MPAC("MlpPolicy", "CartpoleSwingup-RWRL", seed=2, **TINY).learn(120)) for _ in range(2)]
    assert th.equal(*results)


@pytest.mark.parametrize("cls", [MPO, CRPO, VDSafe, RAMU])
def test_errors_name_the_preset(cls):
    with pytest.raises(ValueError, match=f"{cls.__name__} supports only Box .continuous. action spaces"):
        cls("MlpPolicy", gym.make("CartPole-v1"))


def test_each_class_logs_tensorboard_under_its_own_name(tmp_path):
    pytest.importorskip("tensorboard")
    for cls in (MPO, CRPO, MPAC):
        model = cls(
            "MlpPolicy",
            "SafePointMass-v0",
            learning_starts=20,
            train_freq=20,
            gradient_steps=1,
            batch_size=8,
            n_action_samples=4,
            policy_kwargs={"net_arch": [8]},
            tensorboard_log=str(tmp_path),
            seed=0,
        )
        model.learn(40)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["CRPO_1", "MPAC_1", "MPO_1"]


def test_recommended_options_are_the_chosen_candidate_and_the_next_tables_mpac():
    """RECOMMENDED_OPTIONS: what the seventh candidate's protocol ran and the v4 table's ``mpac`` runs; the
    earlier tables ran the fifth candidate's options (the same with the plain penalty and no floor)."""
    from pathlib import Path

    from sb3_mpac.mpac.presets import RECOMMENDED_OPTIONS
    from sb3_mpac.protocol import load_protocol

    root = Path(__file__).resolve().parent.parent
    options = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"]
    assert options["cost_e_step"] == "hinge" and options["lagrange_multiplier_min"] == 2.0

    def on(env_id: str, hyperparams: dict) -> dict:
        """The options as an env reads them: the per-component settings as one number per component."""
        names = gym.make(env_id).get_wrapper_attr("reward_names")
        out = dict(hyperparams)
        for key, default, zero in [("fixed_weights", 1.0, True), ("component_kl_epsilons", 0.01, False)]:
            if key in out:
                out[key] = list(per_component(key, out[key], names, default, allow_zero=zero))
        return out

    cartpole = on("CartpoleSwingup-RWRL", options)  # (the protocols write the cartpole's lists)
    assert cartpole["fixed_weights"] == [0.0, 0.0, 1.0]
    assert cartpole["component_kl_epsilons"] == [0.01, 0.01, 0.1]
    fifth = {k: v for k, v in cartpole.items() if k != "lagrange_multiplier_min"} | {"cost_e_step": "penalty"}

    def variant(protocol: str, label: str) -> dict:
        methods = {m.label: m for m in load_protocol(root / "protocols" / protocol).methods}
        return methods[label].hyperparams

    assert variant("cpu_cartpole_candidate5.yml", "mpac_task_kp03") == fifth
    assert variant("cpu_cartpole_v2.yml", "mpac") == fifth
    assert variant("cpu_cartpole_candidate6.yml", "mpac") == fifth
    assert variant("cpu_cartpole_v3.yml", "mpac") == fifth
    assert variant("cpu_cartpole_candidate7.yml", "mpac_hinge_floor") == cartpole
    assert variant("cpu_cartpole_v4.yml", "mpac") == cartpole
    # carried over to the quadruped as the cartpole's lists: its last component, move_upright, is the task
    # reward there, as `task` is the cartpole's (the names differ, so the named options are refused there)
    assert gym.make("QuadrupedWalk-RWRL").get_wrapper_attr("reward_names")[-1] == "move_upright"
    assert variant("cpu_quadruped.yml", "mpac") == cartpole
    with pytest.raises(ValueError, match="'task'.*not reward components.*move_upright"):
        MPAC("MlpPolicy", gym.make("QuadrupedWalk-RWRL"), **TINY, **options)
    for protocol, base in [("cpu_cartpole_v2.yml", fifth), ("cpu_cartpole_v4.yml", cartpole)]:
        for label, change in [
            ("mpac_nonrobust", {"robust": False}),
            ("mpac_cost_expectation", {"cost_risk": "expectation"}),
        ]:
            assert variant(protocol, label) == {**base, **change}, (protocol, label)
        influence = {k: v for k, v in base.items() if k != "fixed_weights"}
        assert variant(protocol, "mpac_influence") == {**influence, "weighting": "influence"}, protocol

    # the walker's table is the recommendation read on its components: `task` (dm_control's reward) is
    # first there, so it gets the weight and the looser KL bound
    walker = on("WalkerWalk-RWRL", options)
    assert walker["fixed_weights"] == [1.0, 0.0, 0.0] and walker["component_kl_epsilons"] == [0.1, 0.01, 0.01]
    assert variant("cpu_walker.yml", "mpac") == walker
    on_walker = MPAC("MlpPolicy", gym.make("WalkerWalk-RWRL"), **TINY, **options)
    assert th.allclose(on_walker._fixed_phi, th.tensor([1.0, 0.0, 0.0]))

    model = MPAC("MlpPolicy", gym.make("CartpoleSwingup-RWRL"), **TINY, **options)
    assert model.safety == "lagrangian" and model.weighting == "fixed"
    assert model.lagrangian_pid == [0.3, 1.0e-4, 0.0] and model.e_step == "per_component"
    assert th.allclose(model._fixed_phi, th.tensor([0.0, 0.0, 1.0]))
    assert model.cost_e_step == "hinge" and float(model.lagrange_multiplier()) == 2.0  # the floor, untrained
