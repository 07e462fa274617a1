"""The analytic FLOP count of one update equals what torch's FlopCounterMode counts, for every preset."""

import pytest
from stable_baselines3.common.logger import configure
from torch.utils.flop_counter import FlopCounterMode

from sb3_mpac.common.flops import actor_flops, critic_flops, mpac_update_flops
from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC
from sb3_mpac.mpac.presets import CRPO, MPO, RAMU, VDSafe


@pytest.mark.parametrize("cls", [MPAC, MPO, CRPO, VDSafe, RAMU])
def test_analytic_count_matches_flop_counter(cls):
    model = cls(
        "MlpPolicy",
        SafePointMassEnv(),
        learning_starts=0,
        batch_size=16,
        n_action_samples=4,
        n_perturbations=3,
        buffer_size=200,
        train_freq=20,
        gradient_steps=0,
        policy_kwargs=dict(net_arch=dict(pi=[8, 12], qf=[10, 6])),
        seed=0,
    )
    model.set_logger(configure(None, []))
    model.learn(20)
    with FlopCounterMode(display=False) as counter:
        model.train(1, 16)
    flops = mpac_update_flops(
        obs_dim=4,
        action_dim=2,
        n_reward_heads=len(model.component_risks),
        n_critics=2,
        critic_widths=[10, 6],
        actor_widths=[8, 12],
        batch_size=16,
        n_perturbations=3,
        n_action_samples=4,
        robust=model.robust,
        influence=model.weighting == "influence",
    )
    assert flops["total"] == counter.get_total_flops()
    assert flops["total"] == sum(value for key, value in flops.items() if key != "total")
    assert (flops["influence"] > 0) == (model.weighting == "influence" and len(model.component_risks) > 1)


def test_counts_scale_with_rows_and_members():
    one = critic_flops(4, 4, 1, 3, 2, [5, 7])
    assert critic_flops(8, 8, 1, 3, 2, [5, 7]) == 2 * one
    assert critic_flops(4, 4, 3, 3, 2, [5, 7]) == 3 * one
    # forward: 2 * rows * (3*5 + 5*7 + 7*2*2)
    assert actor_flops(4, 3, 2, [5, 7]) == 2 * 4 * (15 + 35 + 28)
    assert actor_flops(4, 3, 2, [5, 7], backward=True) == 3 * actor_flops(4, 3, 2, [5, 7]) - 2 * 4 * 15


def test_bad_arguments():
    with pytest.raises(ValueError, match="backward"):
        critic_flops(4, 4, 1, 3, 2, [5], backward="all")
    with pytest.raises(ValueError, match="batch_size"):
        mpac_update_flops(4, 2, 2, batch_size=0)
    with pytest.raises(ValueError, match="critic_widths"):
        mpac_update_flops(4, 2, 2, critic_widths=[])
