"""The declared-range arrays that every stored reward and cost is checked against."""

import numpy as np

from sb3_mpac.mpac.data_checks import checked_ranges


def test_no_declared_range_checks_nothing():
    assert checked_ranges([None, None]) is None


def test_undeclared_heads_are_unbounded_and_bounds_widen_by_a_float32_step():
    low, high, low_checked, high_checked = checked_ranges([(0.0, 1.0), None, (-2.0, 0.5)])
    np.testing.assert_array_equal(low, [0.0, -np.inf, -2.0])
    np.testing.assert_array_equal(high, [1.0, np.inf, 0.5])
    assert low_checked[1] == -np.inf and high_checked[1] == np.inf
    # One float32 step past a bound (a value on it, rounded when stored) passes; 1e-4 past it does not
    f32_step = float(np.finfo(np.float32).eps)
    assert 1.0 + f32_step <= high_checked[0] and -2.0 - 2 * f32_step >= low_checked[2]
    assert 1.0 + 1e-4 > high_checked[0] and -2.0 - 1e-4 < low_checked[2]


def test_a_budget_for_another_episode_length_is_said_once_with_the_fix(tmp_path):
    import warnings

    import gymnasium as gym
    import pytest

    from sb3_mpac import MPAC
    from sb3_mpac.envs.toy import SafePointMassEnv
    from sb3_mpac.mpac.data_checks import episode_length

    tiny = dict(learning_starts=10, batch_size=8, buffer_size=200, policy_kwargs=dict(net_arch=[8]))
    tiny.update(n_action_samples=2, seed=0, gamma=0.95, train_freq=1, gradient_steps=1)
    # the toy's episodes last 100 steps; the default cost_horizon (1000, the RWRL suite's) is 10x longer
    with pytest.warns(
        UserWarning,
        match=r"cost_limit=10.0 is a budget per episode of cost_horizon=1000 .*"
        r"after 100 steps.*about 1 per episode.*Pass cost_horizon=100",
    ) as record:
        model = MPAC("MlpPolicy", SafePointMassEnv(), cost_limit=10.0, **tiny)
        model.learn(20)
    assert len([w for w in record if "cost_horizon" in str(w.message)]) == 1
    assert episode_length(model) == 100
    # said before training, not again when the trained model is loaded (to evaluate, or to go on)
    model.save(tmp_path / "toy")
    with warnings.catch_warnings(record=True) as loaded:
        warnings.simplefilter("always")
        MPAC.load(tmp_path / "toy", env=SafePointMassEnv())
    assert not [w for w in loaded if "cost_horizon" in str(w.message)]
    # a SubprocVecEnv worker is asked only for the attributes its env has (asking for others kills it)
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vec_env = make_vec_env(SafePointMassEnv, n_envs=1, vec_env_cls=SubprocVecEnv)
    try:
        with pytest.warns(UserWarning, match="after 100 steps"):
            model = MPAC("MlpPolicy", vec_env, cost_limit=10.0, **tiny)
        assert episode_length(model) == 100
    finally:
        vec_env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        MPAC("MlpPolicy", SafePointMassEnv(), cost_limit=10.0, cost_horizon=100, **tiny)
        MPAC("MlpPolicy", SafePointMassEnv(), safety=None, **tiny)  # no budget, nothing to say
    # the TimeLimit counts too, and the shorter of the two ends the episodes
    short = gym.wrappers.TimeLimit(SafePointMassEnv(), max_episode_steps=50)
    with pytest.warns(UserWarning, match="after 50 steps"):
        MPAC("MlpPolicy", short, cost_horizon=100, **tiny)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = MPAC("MlpPolicy", gym.make("CartpoleSwingup-RWRL"), **tiny)  # 1000 steps, as the default
    assert episode_length(model) == 1000
