"""Critic output scales (sb3_mpac.common.value_scale): returns, running std, output-preserving rescale."""

import numpy as np
import pytest
import torch as th

from sb3_mpac.common.value_scale import ValueScale, discounted_returns
from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC
from sb3_mpac.mpac.policies import EnsembleCritic


def test_discounted_returns_restart_at_episode_ends_and_stop_at_the_chunk_end():
    rewards = np.ones((4, 1, 2))
    rewards[:, 0, 1] = [1.0, 2.0, 3.0, 4.0]
    ends = np.array([[False], [True], [False], [False]])
    returns = discounted_returns(rewards, ends, gamma=0.5)
    np.testing.assert_allclose(returns[:, 0, 0], [1.5, 1.0, 1.5, 1.0])
    np.testing.assert_allclose(returns[:, 0, 1], [1 + 0.5 * 2, 2.0, 3 + 0.5 * 4, 4.0])
    with pytest.raises(ValueError, match=r"\(T, n_envs, H\)"):
        discounted_returns(np.ones((4, 2)), ends, 0.5)


def test_value_scale_is_one_before_data_then_the_floored_std():
    scale = ValueScale(2, floor=0.5)
    np.testing.assert_array_equal(scale.scale, [1.0, 1.0])
    data = np.stack([np.random.default_rng(0).normal(0, 3, 1000), np.zeros(1000)], axis=1)
    scale.update(data)
    assert scale.scale[0] == pytest.approx(data[:, 0].std(), rel=1e-3)
    assert scale.scale[1] == 0.5  # a head whose returns never vary: the floor


def test_rescale_keeps_the_critic_outputs():
    critic = EnsembleCritic(3, 2, n_heads=2, n_critics=2, net_arch=[16])
    with th.no_grad():
        critic.out.weight.normal_()
    obs, actions = th.randn(5, 3), th.randn(5, 2)
    before = critic(obs, actions).detach()
    critic.rescale_outputs(th.tensor([10.0, 10.0, 0.1, 0.1]))
    th.testing.assert_close(critic(obs, actions).detach(), before, rtol=1e-5, atol=1e-6)
    with th.no_grad():
        th.testing.assert_close(critic(obs, actions), before, rtol=1e-5, atol=1e-6)  # no-grad path too
    # A state dict from before output_scale existed loads with scale 1
    old = {k: v for k, v in critic.state_dict().items() if k != "output_scale"}
    fresh = EnsembleCritic(3, 2, n_heads=2, n_critics=2, net_arch=[16])
    fresh.load_state_dict(old)
    assert th.equal(fresh.output_scale, th.ones(4))


def test_mpac_scales_each_head_by_its_returns_and_saves_the_statistics(tmp_path):
    kwargs = dict(
        learning_starts=200,
        train_freq=100,
        batch_size=32,
        n_action_samples=4,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
        normalize_values=True,
    )
    model = MPAC("MlpPolicy", SafePointMassEnv(), **kwargs)
    model.learn(300)
    scale = model.critic.output_scale.view(model.critic.n_heads, model.n_critics)
    assert th.equal(scale[:, 0], scale[:, 1])  # twins share their head's scale
    assert th.all(scale[:-1] > 1.0)  # 100-step episodes of rewards in [0, 1]: returns spread well above 1
    assert th.equal(model.critic_target.output_scale, model.critic.output_scale)
    model.save(tmp_path / "m.zip")
    loaded = MPAC.load(tmp_path / "m.zip", env=SafePointMassEnv())
    assert th.equal(loaded.critic.output_scale, model.critic.output_scale)
    assert loaded._value_scale.rms.count == model._value_scale.rms.count
    off = MPAC("MlpPolicy", SafePointMassEnv(), **{**kwargs, "normalize_values": False})
    off.learn(300)
    assert th.equal(off.critic.output_scale, th.ones(off.critic.n_members))
