"""Save / load round trips (the sb3-contrib pattern): predictions, duals, optimizers, replay buffer."""

import numpy as np
import pytest
import torch as th

from sb3_mpac import CRPO, MPAC, MPO, RAMU, VDSafe
from sb3_mpac.envs.toy import SafePointMassEnv

TINY = dict(
    learning_starts=30,
    train_freq=20,
    batch_size=16,
    buffer_size=500,
    n_action_samples=4,
    n_perturbations=3,
    policy_kwargs=dict(net_arch=[16, 16]),
    seed=0,
)
DUALS = [
    "temperature",
    "temperature_penalty",
    "raw_dual_kl_mean",
    "raw_dual_kl_std",
    "raw_lagrange_multiplier",
]


def trained(cls=MPAC, **kwargs):
    model = cls("MlpPolicy", SafePointMassEnv(), **{**TINY, **kwargs})
    return model.learn(120)


@pytest.mark.parametrize("safety", ["crpo", "lagrangian"])
def test_round_trip_predictions_duals_and_optimizers(tmp_path, safety):
    model = trained(safety=safety)
    obs = np.random.default_rng(0).normal(size=(8, 4)).astype(np.float32)
    action, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model.zip")
    loaded = MPAC.load(tmp_path / "model.zip", env=SafePointMassEnv())
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], action)
    for key, value in model.policy.state_dict().items():
        assert th.equal(value, loaded.policy.state_dict()[key]), key
    for name in DUALS:
        assert th.equal(getattr(model, name), getattr(loaded, name)), name
    assert loaded.component_risks == model.component_risks and loaded.safety == safety
    # Optimizer states restored (Adam moments)
    for name in ("dual_optimizer", "lagrange_optimizer"):
        saved_state, loaded_state = getattr(model, name).state_dict(), getattr(loaded, name).state_dict()
        for index, state in saved_state["state"].items():
            for key, value in state.items():
                restored = loaded_state["state"][index][key]
                assert th.equal(th.as_tensor(value), th.as_tensor(restored)), (name, key)
    steps = [m.actor.optimizer.state_dict()["state"][0]["step"] for m in (model, loaded)]
    assert steps[0] == steps[1]
    # The loaded duals are the tensors the loaded optimizers train: still trainable
    assert loaded.dual_optimizer.param_groups[0]["params"][0] is loaded.raw_dual_kl_mean
    assert loaded.lagrange_optimizer.param_groups[0]["params"][0] is loaded.raw_lagrange_multiplier
    before = {name: getattr(loaded, name).detach().clone() for name in DUALS}
    loaded.learn(60, reset_num_timesteps=False)
    changed = [name for name in DUALS if not th.equal(before[name], getattr(loaded, name))]
    expected = {"raw_dual_kl_mean", "raw_dual_kl_std", "temperature"}
    expected |= {"raw_lagrange_multiplier"} if safety == "lagrangian" else set()
    assert expected <= set(changed)


def test_replay_buffer_round_trip(tmp_path):
    model = trained()
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = MPAC.load(_saved(model, tmp_path), env=SafePointMassEnv())
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    for name in ("vector_rewards", "costs", "observations", "actions", "rewards"):
        np.testing.assert_array_equal(getattr(loaded.replay_buffer, name), getattr(model.replay_buffer, name))
    assert loaded.replay_buffer.pos == model.replay_buffer.pos and loaded.replay_buffer.reward_dim == 2
    data = loaded.replay_buffer.sample(8)
    assert data.vector_rewards.shape == (8, 2) and data.costs.shape == (8, 1)
    loaded.learn(40, reset_num_timesteps=False)  # trains on the restored buffer


def _saved(model, tmp_path):
    path = tmp_path / "model.zip"
    model.save(path)
    return path


def test_load_with_learning_rate_zero_as_rl_zoo_enjoy(tmp_path):
    path = _saved(trained(), tmp_path)
    custom_objects = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    loaded = MPAC.load(path, env=SafePointMassEnv(), custom_objects=custom_objects)
    actor_before = [p.detach().clone() for p in loaded.actor.parameters()]
    probe_obs, probe_actions = th.randn(8, 4), th.rand(8, 2) * 2 - 1
    with th.no_grad():
        q_before = loaded.critic(probe_obs, probe_actions)
    loaded.learn(60, reset_num_timesteps=False)
    assert all(th.equal(a, b) for a, b in zip(actor_before, loaded.actor.parameters(), strict=True))
    # The critics' Q-values stay (normalize_values may re-express them in new units: the final layer
    # and its output scale change together)
    with th.no_grad():
        th.testing.assert_close(loaded.critic(probe_obs, probe_actions), q_before, rtol=1e-5, atol=1e-5)
    obs = np.zeros((2, 4), np.float32)
    assert loaded.predict(obs, deterministic=True)[0].shape == (2, 2)


@pytest.mark.parametrize(
    ("saved", "loaded_as"), [("composite", "per_component"), ("per_component", "composite")]
)
def test_load_with_another_e_step_continues_training(tmp_path, saved, loaded_as):
    # scripts/rest_intervention.py continues a saved model with one setting changed
    model = trained(e_step=saved)
    path = _saved(model, tmp_path)
    loaded = MPAC.load(path, env=SafePointMassEnv(), e_step=loaded_as)
    n_heads = len(loaded.component_risks) + 1  # the reward heads and the cost
    assert loaded.temperature.shape == ((n_heads,) if loaded_as == "per_component" else ())
    # every new temperature starts at the saved one(s)' mean
    assert th.allclose(loaded.temperature, model.temperature.mean().expand_as(loaded.temperature))
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.num_timesteps == 180 and th.isfinite(loaded.temperature).all()


@pytest.mark.parametrize("cls", [MPO, CRPO, VDSafe, RAMU])
def test_presets_load_as_their_class(tmp_path, cls):
    model = cls("MlpPolicy", SafePointMassEnv(), **TINY)
    path = _saved(model, tmp_path)
    loaded = cls.load(path, env=None)
    assert type(loaded) is cls
    assert (loaded.robust, loaded.safety, loaded.weighting) == (model.robust, model.safety, model.weighting)
    obs = np.zeros((1, 4), np.float32)
    expected = model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)


def test_loading_the_wrong_file_says_what_it_is(tmp_path):
    from stable_baselines3 import SAC

    SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8])).save(tmp_path / "sac")
    with pytest.raises(ValueError, match=r"sac.zip holds a model of another .*stable_baselines3.sac"):
        MPAC.load(tmp_path / "sac", env=SafePointMassEnv())
    path = _saved(trained(), tmp_path)
    wrong_class = "holds an sb3_mpac MPAC model, not one of class MPO: load it with MPAC.load"
    with pytest.raises(ValueError, match=wrong_class):
        MPO.load(path, env=SafePointMassEnv())
    truncated = tmp_path / "truncated.zip"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ValueError, match="truncated.zip is not a complete model zip"):
        MPAC.load(truncated)
    assert type(MPAC.load(path, env=SafePointMassEnv())) is MPAC  # and the right class loads it


def test_policy_kwargs_of_the_caller_are_not_changed():
    policy_kwargs = dict(net_arch=[8, 8])
    MPAC("MlpPolicy", SafePointMassEnv(), policy_kwargs=policy_kwargs, learning_starts=10)
    assert policy_kwargs == dict(net_arch=[8, 8])
