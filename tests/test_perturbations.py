"""Physical perturbations: model edits, dynamics, schedulers, seeding and bad specs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from dm_control.suite import cartpole, common, quadruped, walker

import sb3_mpac  # noqa: F401  (registers the ids)
from sb3_mpac.envs.perturbations import PARAMETERS, base_model_xml, parse_perturb_spec, perturbed_model_xml

PHYSICS = {"cartpole": cartpole.Physics, "walker": walker.Physics, "quadruped": quadruped.Physics}
TASK = {"cartpole": "swingup", "walker": "walk", "quadruped": "walk"}
MODEL_FIELDS = ("body_mass", "body_pos", "geom_size", "geom_pos", "dof_damping", "geom_friction")


def build(domain, param=None, value=None):
    task = TASK[domain]
    xml = base_model_xml(domain, task) if param is None else perturbed_model_xml(domain, task, param, value)
    return PHYSICS[domain].from_xml_string(xml, common.ASSETS)


def rollout(env, seed=0, n=40):
    obs, info = env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(
        env.action_space.low, env.action_space.high, (n, *env.action_space.shape)
    )
    out = [obs]
    for a in actions:
        obs, _, _, _, info = env.step(a)
        out.append(obs)
    return np.array(out), info


def test_parameter_table_matches_facts():
    expected = {
        "cartpole": {
            "pole_length": (1.0, 0.3, 3.0),
            "pole_mass": (0.1, 0.1, 10),
            "joint_damping": (2e-6, 2e-6, 0.2),
            "slider_damping": (5e-4, 5e-4, 3.0),
        },
        "walker": {
            "torso_length": (0.3, 0.1, 0.7),
            "thigh_length": (0.225, 0.1, 0.7),
            "joint_damping": (0.1, 0.1, 10),
            "contact_friction": (0.7, 0.01, 2),
        },
        "quadruped": {
            "torso_density": (1000, 500, 10000),
            "shin_length": (0.25, 0.25, 2.0),
            "joint_damping": (30, 10, 150),
            "contact_friction": (1.5, 0.1, 4.5),
        },
    }
    for domain, params in expected.items():
        assert list(PARAMETERS[domain]) == list(params)
        for name, (nominal, low, high) in params.items():
            p = PARAMETERS[domain][name]
            assert (p.nominal, p.low, p.high) == pytest.approx((nominal, low, high))


@pytest.mark.parametrize("domain", ["cartpole", "walker", "quadruped"])
def test_nominal_values_rebuild_the_task_model(domain):
    base = build(domain)
    for name, p in PARAMETERS[domain].items():
        rebuilt = build(domain, name, p.nominal)
        for field in MODEL_FIELDS:
            a, b = getattr(base.model, field), getattr(rebuilt.model, field)
            if domain == "quadruped" and name == "contact_friction" and field == "geom_friction":
                # the floor's friction is set to the toes' (MuJoCo takes the larger: same contacts)
                floor = base.model.name2id("floor", "geom")
                a, b = np.delete(a, floor, 0), np.delete(b, floor, 0)
            np.testing.assert_allclose(a, b, err_msg=f"{domain} {name} {field}")


def test_pole_length_changes_length_and_mass():
    base, longer = build("cartpole"), build("cartpole", "pole_length", 1.2)
    assert longer.named.model.geom_size["pole_1", 1] == pytest.approx(0.6)  # capsule half-length
    assert base.named.model.geom_size["pole_1", 1] == pytest.approx(0.5)
    assert longer.named.model.body_mass["pole_1"] == pytest.approx(0.12)
    assert build("cartpole", "pole_mass", 2.0).named.model.body_mass["pole_1"] == pytest.approx(2.0)
    assert build("cartpole", "slider_damping", 1.0).named.model.dof_damping["slider"] == pytest.approx(1.0)
    assert build("cartpole", "joint_damping", 0.1).named.model.dof_damping["hinge_1"] == pytest.approx(0.1)


def test_walker_torso_and_thigh_length_change_the_geoms():
    base, torso = build("walker"), build("walker", "torso_length", 0.45)
    assert torso.named.model.geom_size["torso", 1] == pytest.approx(0.45)
    assert torso.named.model.body_pos["left_thigh", 2] == pytest.approx(-0.45)
    assert torso.named.model.body_mass["torso"] > base.named.model.body_mass["torso"]
    thigh = build("walker", "thigh_length", 0.3)
    assert thigh.named.model.geom_size["right_thigh", 1] == pytest.approx(0.3)
    assert thigh.named.model.body_pos["right_leg", 2] == pytest.approx(-(0.25 + 0.6))
    friction = build("walker", "contact_friction", 1.3)
    assert friction.named.model.geom_friction["floor", 0] == pytest.approx(1.3)
    assert friction.named.model.geom_friction["left_foot", 0] == pytest.approx(1.3)


def test_quadruped_torso_density_scales_the_torso_mass():
    base, dense = build("quadruped"), build("quadruped", "torso_density", 2000.0)
    assert base.named.model.body_mass["torso"] == pytest.approx(67.86, abs=0.01)
    # torso body = torso geom (density) + two massless eyes
    assert dense.named.model.body_mass["torso"] == pytest.approx(2 * 67.86, abs=0.02)
    shin = build("quadruped", "shin_length", 0.5)
    assert shin.named.model.body_pos["ankle_back_left"] == pytest.approx([0.5, 0, -0.5])


def test_quadruped_contact_friction_sets_toes_and_the_floor_as_rwrl():
    friction = build("quadruped", "contact_friction", 2.0)
    np.testing.assert_allclose(friction.named.model.geom_friction["floor"], [2.0, 0.1, 0.1])
    toe = friction.named.model.geom_friction["toe_front_left"]
    assert toe[0] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "env_id, param, value",
    [
        ("CartpoleSwingup-RWRL", "pole_length", 1.2),
        ("WalkerWalk-RWRL", "torso_length", 0.45),
        ("QuadrupedWalk-RWRL", "torso_density", 1500.0),
    ],
)
def test_perturbation_changes_dynamics_and_nominal_value_does_not(env_id, param, value):
    nominal_obs, info = rollout(gym.make(env_id))
    assert info["perturbation"] == {}
    perturbed_obs, info = rollout(gym.make(env_id, perturb_spec={"param": param, "value": value}))
    assert info["perturbation"] == {param: value}
    assert not np.allclose(nominal_obs[1:], perturbed_obs[1:])
    if env_id != "QuadrupedWalk-RWRL":  # quadruped's nominal rebuild differs in the floor friction entry
        nominal = PARAMETERS[gym.make(env_id).unwrapped.domain][param].nominal
        same_obs, _ = rollout(gym.make(env_id, perturb_spec={"param": param, "value": nominal}))
        np.testing.assert_array_equal(nominal_obs, same_obs)


def test_fixed_value_rebuilds_once_and_shows_in_info():
    env = gym.make("CartpoleSwingup-RWRL", perturb_spec={"param": "pole_mass", "value": 0.5})
    wrapper = env.get_wrapper_attr("n_rebuilds")
    assert wrapper == 0
    for seed in range(3):
        _, info = env.reset(seed=seed)
        assert info["perturbation"] == {"pole_mass": 0.5}
        step_info = env.step(env.action_space.sample())[4]
        assert step_info["perturbation"] == {"pole_mass": 0.5}
    assert env.get_wrapper_attr("n_rebuilds") == 1
    assert env.unwrapped.physics.named.model.body_mass["pole_1"] == pytest.approx(0.5)


def test_uniform_scheduler_in_range_seeded_and_periodic():
    spec = {"param": "pole_length", "scheduler": "uniform", "min": 0.8, "max": 1.3, "period": 2}
    env = gym.make("CartpoleSwingup-RWRL", perturb_spec=spec)

    def values(seed, n=6):
        out = [env.reset(seed=seed)[1]["perturbation"]["pole_length"]]
        out += [env.reset()[1]["perturbation"]["pole_length"] for _ in range(n - 1)]
        return out

    first = values(11)
    assert all(0.8 <= v <= 1.3 for v in first)
    assert first[0] == first[1] and first[2] == first[3] and first[4] == first[5]  # period 2
    assert len(set(first)) == 3
    assert values(11) == first  # follows the seed
    other = values(12)
    assert other != first
    # the model really carries the current value
    assert env.unwrapped.physics.named.model.geom_size["pole_1", 1] == pytest.approx(other[-1] / 2)
    assert env.unwrapped.physics.named.model.body_mass["pole_1"] == pytest.approx(other[-1] / 10)


def test_uniform_draws_cover_the_range():
    spec = {"param": "torso_density", "scheduler": "uniform", "min": 750.0, "max": 1250.0}
    parsed = parse_perturb_spec("quadruped", spec)
    draws = np.array([parsed.sample(np.random.default_rng(s)) for s in range(200)])
    assert draws.min() >= 750.0 and draws.max() <= 1250.0
    assert draws.min() < 800.0 and draws.max() > 1200.0


@pytest.mark.parametrize(
    "spec, words",
    [
        ({"param": "pole_width", "value": 1.0}, ["pole_width", "pole_length", "slider_damping"]),
        ({"param": "pole_length", "value": 5.0}, ["5.0", "[0.3, 3.0]"]),
        ({"param": "pole_length", "value": 0.1}, ["0.1", "[0.3, 3.0]"]),
        ({"param": "pole_length", "scheduler": "uniform", "min": 1.2, "max": 0.9}, ["1.2", "0.9", "min"]),
        ({"param": "pole_length", "scheduler": "uniform", "min": 0.2, "max": 0.9}, ["0.2", "[0.3, 3.0]"]),
        (
            {"param": "pole_length", "scheduler": "random_walk", "min": 0.9, "max": 1.1},
            ["random_walk", "constant", "uniform"],
        ),
        ({"param": "pole_length", "scheduler": "uniform", "min": 0.9}, ["max"]),
        (
            {"param": "pole_length", "scheduler": "uniform", "min": 0.9, "max": 1.1, "period": 0},
            ["period", "0"],
        ),
        ({"param": "pole_length", "value": 1.0, "period": 3}, ["period", "value"]),
        ({"param": "pole_length"}, ["value"]),
        ({"value": 1.0}, ["param", "pole_length"]),
        ({"param": "pole_length", "value": "long"}, ["long", "number"]),
        ("pole_length", ["pole_length", "dict"]),
    ],
)
def test_bad_perturb_specs(spec, words):
    with pytest.raises(ValueError) as err:
        gym.make("CartpoleSwingup-RWRL", perturb_spec=spec)
    for word in words:
        assert word in str(err.value)


def test_parameters_are_per_domain():
    with pytest.raises(ValueError, match="'pole_length'.*torso_density"):
        gym.make("QuadrupedRun-RWRL", perturb_spec={"param": "pole_length", "value": 1.0})
    with pytest.raises(ValueError, match="10.5.*\\[0.1, 10.0\\]"):
        gym.make("WalkerRun-RWRL", perturb_spec={"param": "joint_damping", "value": 10.5})
