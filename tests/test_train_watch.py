"""sb3_mpac.common.train_watch: the values each training block logged reach the callback."""

from sb3_mpac import MPAC
from sb3_mpac.common.train_watch import on_train_block
from sb3_mpac.envs.toy import RestTrapEnv


def test_each_training_block_reports_its_train_values():
    model = MPAC(
        "MlpPolicy",
        RestTrapEnv(),
        policy_kwargs=dict(net_arch=[8]),
        learning_starts=20,
        train_freq=10,
        gradient_steps=2,
        batch_size=16,
        safety="lagrangian",
        seed=0,
        device="cpu",
    )
    blocks: list[dict[str, float]] = []
    on_train_block(model, blocks.append)
    model.learn(60)
    assert len(blocks) == 4  # after the rollouts ending at steps 30, 40, 50, 60 (learning starts at 20)
    keys = {"train/cost_estimate", "train/lagrange_multiplier", "train/phi_task"}
    assert all(set(block) >= keys for block in blocks)
    assert all(isinstance(v, float) for b in blocks for v in b.values())
    assert blocks[-1]["train/n_updates"] == model._n_updates
