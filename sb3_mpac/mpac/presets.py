"""The paper's baselines (Section 6, Table 1) as MPAC with other defaults: no copied training loop.

Each class only changes default arguments of :class:`~sb3_mpac.mpac.mpac.MPAC`, so ``MPO.load``
returns an ``MPO`` and a saved zip records which baseline it is. Every default can still be
overridden by keyword.

- :class:`MPO`: scalar reward, expectation, no perturbations, unconstrained.
- :class:`CRPO`: MPO plus the CRPO switch on the cost critic.
- :class:`VDSafe`: vector reward with fixed (equal by default) weights, CRPO, no perturbations.
- :class:`RAMU`: scalar reward, Wang_0.75 over perturbed next states for reward and cost, CRPO, as
  its reference implementation (Queeney & Benosman 2023, github.com/jqueeney/robust-safe-rl).
- :class:`MPACPaper`: MPAC exactly as the paper specifies its policy step and constraint (one E-step on
  the composite of Eq. 11, the raw influences of Eq. 9-10, the constraint estimated on the replay batch
  as Eq. 14 writes it), whatever :class:`~sb3_mpac.mpac.mpac.MPAC`'s defaults are.
- Domain Randomization is MPO trained on envs whose parameter is drawn uniformly at every reset::

      from sb3_mpac import MPO
      from sb3_mpac.envs import make_dr_env
      model = MPO("MlpPolicy", make_dr_env("CartpoleSwingup-RWRL"))
"""

from typing import Any

from sb3_mpac.mpac.mpac import MPAC


class MPO(MPAC):
    """
    MPO (Abdolmaleki et al. 2018): MPAC with ``use_vector_reward=False``, ``robust=False``,
    ``safety=None`` and ``reward_risks="expectation"``. All other arguments as in :class:`MPAC`.

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from
    :param use_vector_reward: Default False (the scalar reward is the single component)
    :param robust: Default False (plain TD target with the real next state)
    :param safety: Default None (unconstrained)
    :param reward_risks: Default ``"expectation"``
    :param kwargs: Any other :class:`MPAC` argument
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *args: Any,
        use_vector_reward: bool = False,
        robust: bool = False,
        safety: str | None = None,
        reward_risks: str | list[str] | None = "expectation",
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            *args,
            use_vector_reward=use_vector_reward,
            robust=robust,
            safety=safety,
            reward_risks=reward_risks,
            **kwargs,
        )


class CRPO(MPO):
    """
    CRPO (Xu et al. 2021) on MPO: :class:`MPO` with ``safety="crpo"``.

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from
    :param safety: Default ``"crpo"``
    :param kwargs: Any other :class:`MPAC` argument
    """

    def __init__(self, policy: Any, env: Any, *args: Any, safety: str | None = "crpo", **kwargs: Any):
        super().__init__(policy, env, *args, safety=safety, **kwargs)


class VDSafe(MPAC):
    """
    VD-Safe: value decomposition with fixed weights plus CRPO: MPAC with ``weighting="fixed"``
    (equal weights unless ``fixed_weights`` is given), ``robust=False`` and
    ``reward_risks="expectation"``.

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from
    :param weighting: Default ``"fixed"``
    :param robust: Default False
    :param reward_risks: Default ``"expectation"`` for every component
    :param safety: Default ``"crpo"``
    :param kwargs: Any other :class:`MPAC` argument
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *args: Any,
        weighting: str = "fixed",
        robust: bool = False,
        reward_risks: str | list[str] | None = "expectation",
        safety: str | None = "crpo",
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            *args,
            weighting=weighting,
            robust=robust,
            reward_risks=reward_risks,
            safety=safety,
            **kwargs,
        )


class RAMU(MPAC):
    """
    RAMU (Queeney & Benosman 2023): MPAC with ``use_vector_reward=False``, ``robust=True``,
    ``reward_risks="wang_0.75"``, ``cost_risk="wang_0.75"`` and ``safety="crpo"``; and, as its reference
    implementation does, perturbations ``x ~ U[-0.2, 0.2]`` (it draws ``2 * 0.1 * (2u - 1)``) and one
    independent target-actor action per perturbed next state (``target_action_samples=1``,
    ``shared_target_noise=False``: its risk measure also sees that action noise).

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from
    :param use_vector_reward: Default False
    :param robust: Default True
    :param reward_risks: Default ``"wang_0.75"``
    :param cost_risk: Default ``"wang_0.75"`` (the highest costs rank worst)
    :param safety: Default ``"crpo"``
    :param perturbation_epsilon: Default 0.2
    :param target_action_samples: Default 1
    :param shared_target_noise: Default False
    :param kwargs: Any other :class:`MPAC` argument
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *args: Any,
        use_vector_reward: bool = False,
        robust: bool = True,
        perturbation_epsilon: float = 0.2,
        target_action_samples: int = 1,
        shared_target_noise: bool = False,
        reward_risks: str | list[str] | None = "wang_0.75",
        cost_risk: str = "wang_0.75",
        safety: str | None = "crpo",
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            *args,
            use_vector_reward=use_vector_reward,
            robust=robust,
            perturbation_epsilon=perturbation_epsilon,
            target_action_samples=target_action_samples,
            shared_target_noise=shared_target_noise,
            reward_risks=reward_risks,
            cost_risk=cost_risk,
            safety=safety,
            **kwargs,
        )


#: The options in which the paper's MPAC may differ from :class:`MPAC`'s defaults (``MPACPaper`` pins them)
PAPER_OPTIONS: dict[str, Any] = {
    "e_step": "composite",
    "influence_normalize": False,
    "constraint_states": "replay",
}


class MPACPaper(MPAC):
    """
    MPAC as the paper writes it: ``e_step="composite"`` (one E-step on Eq. 11's composite, Eq. 14),
    ``influence_normalize=False`` (the raw influences of Eq. 9-10) and ``constraint_states="replay"``
    (the constraint's cost estimate over the replay batch, Eq. 14). Every other default is
    :class:`MPAC`'s (the paper's Table 2 and App. D.4). The Zoo name is ``mpac_paper``.

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from
    :param e_step: Default ``"composite"``
    :param influence_normalize: Default False
    :param constraint_states: Default ``"replay"``
    :param kwargs: Any other :class:`MPAC` argument
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *args: Any,
        e_step: str = PAPER_OPTIONS["e_step"],
        influence_normalize: bool = PAPER_OPTIONS["influence_normalize"],
        constraint_states: str = PAPER_OPTIONS["constraint_states"],
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            *args,
            e_step=e_step,
            influence_normalize=influence_normalize,
            constraint_states=constraint_states,
            **kwargs,
        )


#: MPAC options recommended per task, chosen by measurement at CPU scale (docs/rest_trap.md): with
#: them MPAC swings the cartpole up within the budget where the paper's configuration stands still.
#: ``MPAC("MlpPolicy", env, **RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"])``. For the cartpole
#: swing-up: one KL-bounded E-step per component (MO-MPO, Abdolmaleki et al. 2020) with the task
#: component preferred, the cost as a hinge penalty on each head (``Q_i - lambda max(0, Q_c - B)``,
#: actions within the budget are not pushed towards lower cost), the PID Lagrangian (Stooke et al.
#: 2020) with K_P 0.3 on the recent episodes' states and a floor of 2 on the multiplier it uses, and
#: the policy step on dm_control's task reward alone (its robust CVaR critic; the other components'
#: critics are trained and logged but weigh 0). Chosen at 2 x 64 networks, learning rate 1e-3 and 100k
#: steps (docs/rest_trap.md, candidate 7: seeds 70-72 beside CRPO, 596 mean nominal return at cost 0
#: against 246); not measured at the paper's scale or on other tasks. The per-component settings name
#: the component (``{"task": ..., "*": ...}``), so on an env with a ``task`` component they prefer it
#: whatever the order (the walker's is first), and on one without it they are refused by name.
RECOMMENDED_OPTIONS: dict[str, dict[str, Any]] = {
    "CartpoleSwingup-RWRL": {
        "safety": "lagrangian",
        "constraint_states": "recent",
        "e_step": "per_component",
        "component_kl_epsilons": {"task": 0.1, "*": 0.01},
        "cost_e_step": "hinge",
        "lagrange_multiplier_min": 2.0,
        "lagrangian_pid": [0.3, 1.0e-4, 0.0],
        "weighting": "fixed",
        "fixed_weights": {"task": 1.0, "*": 0.0},
    },
}
