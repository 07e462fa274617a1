"""Multi-Perspective Actor-Critic (MPAC) as a Stable-Baselines3 off-policy algorithm."""

from collections import deque
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import ProgressBarCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import safe_mean
from torch.autograd.profiler import record_function

from sb3_mpac.common.arguments import (
    HyperparameterError,
    check_names,
    checked_keywords,
    keyword_names,
    per_component,
)
from sb3_mpac.common.buffers import (
    IncompatibleBufferError,
    MultiObjectiveReplayBuffer,
    MultiObjectiveReplayBufferSamples,
)
from sb3_mpac.common.graphs import CapturedStep
from sb3_mpac.common.guard import divergence_verdict, target_bounds
from sb3_mpac.common.influence import composite_q, fixed_weights, influence_weights, per_head_action_grads
from sb3_mpac.common.mpo import (
    action_penalty,
    decoupled_kl,
    dual_value,
    e_step_weights,
    inverse_softplus,
    kl_dual_loss,
    kl_penalty,
    mixture_e_step_weights,
    mstep_nll,
    solve_temperatures,
)
from sb3_mpac.common.risk import risk_aggregate, risk_weights
from sb3_mpac.common.safety import (
    PID_MULTIPLIER,
    crpo_use_cost,
    discounted_budget,
    hinge_cost,
    lagrangian_objective,
    multiplier_loss,
    multiplier_value,
    pid_initial_state,
    pid_multiplier,
    safe_objective,
)
from sb3_mpac.common.train_watch import BlockProgress
from sb3_mpac.common.uncertainty import check_epsilon, perturb_next_states
from sb3_mpac.common.value_scale import ValueScale, discounted_returns
from sb3_mpac.mpac.arguments import (
    check_action_space,
    check_hyperparameters,
    check_saved_model,
    resolve_components,
)
from sb3_mpac.mpac.data_checks import (
    check_declared_ranges,
    checked_ranges,
    declared_ranges,
    divergence_error,
    warn_cost_horizon,
    warn_missing_info,
    warn_norm_reward,
)
from sb3_mpac.mpac.policies import EnsembleCritic, GaussianActor, MlpPolicy, MPACPolicy

SelfMPAC = TypeVar("SelfMPAC", bound="MPAC")


class UpdateNoise(NamedTuple):
    """
    The random numbers of one update, drawn before it from the global torch RNG in Algorithm 1's
    order (so an update is a function of its sample and its noise, which is what a CUDA graph needs).
    """

    #: ``U[0, 1)`` of the perturbed next states, ``(n, B, d)``; ``(0, B, d)`` when not robust
    perturbation: th.Tensor
    #: ``N(0, 1)`` of the target actor's K next actions per next state, ``(K, n * B, A)`` (``(K, B, A)``
    #: when not robust or with ``shared_target_noise``: the same draws for the n perturbed copies)
    target_action: th.Tensor
    #: ``N(0, 1)`` of the E-step's N sampled actions, ``(N, B, A)``
    e_step: th.Tensor
    #: States drawn from the newest transitions where the constraint is estimated
    #: (``constraint_states="recent"``), ``(B, d)``; ``(0, d)`` when it is estimated on the batch
    constraint_obs: th.Tensor


class MPAC(OffPolicyAlgorithm):
    """
    Multi-Perspective Actor-Critic (MPAC): safe, multi-objective, robust off-policy RL on top of MPO.

    One update (Algorithm 1) follows the data path: replay sample ``(s, a, r_vec, c, s')`` ->
    n perturbed next states (App. D.1) -> target actor and target critic ensemble -> sorted,
    risk-weighted TD targets per head (Eq. 7, 8, 27-29) -> critic step -> influence weights
    ``phi(s)`` (Eq. 9-10) -> composite Q (Eq. 11) over N sampled actions -> safety switch picks the
    objective (Eq. 13-14) -> MPO E-step (temperature) and M-step with decoupled KL duals (App. D.4)
    -> actor step -> EMA targets. Defaults are the paper's (Table 2, App. D.4).

    The critic has ``m`` reward heads (one per reward component) and a cost head, each with
    ``n_critics`` twins; targets use the twin minimum for rewards and the twin maximum for the cost.

    Influence weights: the circular dependency phi <-> Q of Sec. 4.2 is resolved as a fixed-point
    iteration across updates: in every update phi(s) is recomputed from the current online critic's
    action gradients at ``a = mean of pi(s)`` by ``influence_iters`` steps of
    ``phi <- softmax(I(s; phi) / tau)`` started from uniform weights (see
    ``sb3_mpac.common.influence``), the policy is improved against the resulting composite, and the
    next update measures the influences again under the new critics and policy.

    Budget: ``cost_limit`` is the per-episode budget B on the undiscounted cost. The cost critic
    estimates a discounted sum, so B is compared on the discounted scale
    ``(B / cost_horizon) / (1 - gamma)`` (``sb3_mpac.common.safety.discounted_budget``; 10 for the
    defaults). The cost estimate is, by default, the mean cost-Q of the E-step's critic (``e_step_critic``,
    the online critic by default) over the batch states and sampled actions; ``constraint_states`` names
    the other estimates.

    :param policy: The policy model to use (``"MlpPolicy"``)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: Learning rate of actor and critic (Adam); can be a function of the remaining
        progress (from 1 to 0)
    :param buffer_size: Size of the replay buffer
    :param learning_starts: How many environment steps to collect before learning starts
    :param batch_size: Minibatch size of each gradient update
    :param tau: Soft update coefficient of the target critic and target actor (EMA)
    :param target_update_interval: Update the target networks every this many updates (with ``tau``;
        ``tau=1.0, target_update_interval=100`` is Acme's periodic copy); 1 (the paper): every update
    :param actor_target_update_interval: The target policy, which the E-step samples and the M-step's
        KL bounds refer to, is a copy of the policy made every this many updates (Acme's MPO, 100);
        ``None``: it moves with the critics' targets (``tau``, ``target_update_interval``; the RAMU
        reference)
    :param gamma: Discount factor
    :param train_freq: Update the model every ``train_freq`` steps (Table 2: env batch of 3000)
    :param gradient_steps: Gradient steps per rollout; -1 means as many as env steps collected
        (one update per env step, Table 2)
    :param n_critics: Twin critics per head (the min over twins for rewards, max for the cost)
    :param n_perturbations: Perturbed next states n per transition (App. D.1)
    :param perturbation_epsilon: Magnitude eps of the perturbations ``x ~ U[-eps, eps]^d``
    :param cost_perturbation_epsilon: The cost head's own magnitude eps_c (a float or per-dimension
        tensor, as ``perturbation_epsilon``): its TD target's n perturbed next states are the reward heads'
        with the same draws ``u`` rescaled, ``x = eps_c (2u - 1)``, so only the cost critic covers the
        wider set (one more target pass on n next states). ``None`` (default, the paper's App. D.1): one
        set for every head. Not in the paper: measured for the cartpole's grid, whose pole lengths change
        the pole's g / L by up to 33% where eps = 0.1 covers about 10% (docs/rest_trap.md, screen 19)
    :param n_action_samples: Actions N sampled per state from the target actor in the E-step
    :param e_step_critic: Which critics score the E-step's sampled actions (and give the cost
        estimate): ``"target"`` (Acme, the RAMU reference) or ``"online"`` (the critics just updated)
    :param td_policy: Which policy draws the TD targets' next actions a' ~ pi(s'): ``"target"`` (the
        target actor: Acme, the RAMU reference) or ``"online"`` (the policy being trained, as Eq. 29
        writes Q(s', pi(s')), and as SAC does)
    :param cost_target_action: The next action of the cost head's TD target. ``"sampled"`` (Eq. 29,
        as for the reward heads): ``a' ~ pi(s')``, so ``Q_c`` is the cost-to-go of the exploring
        policy. ``"mean"``: the mean action of the policy ``td_policy`` names, so ``Q_c`` is the
        cost-to-go of the deterministic policy, the one evaluated and deployed
        (``predict(deterministic=True)``), and the constraint (and the cost's share of the E-step) is
        on that policy: the noiseless target of a deterministic policy (as DDPG's; TD3 adds smoothing
        noise), for the cost head only; one more target-critic pass on the next states. For tasks where
        exploration costs much more than the mean action (on the cartpole the two were measured close:
        ``scripts/cost_estimate_check.py``)
    :param target_action_samples: Next actions K drawn from the target actor per (perturbed) next
        state; the target critic's values are averaged over them before the risk measure, so that
        the risk is over the perturbed models of E_{a' ~ pi}[Q(s', a')] (Eq. 7-8), not over action noise
    :param shared_target_noise: Use the same K standard-normal draws for the n perturbed copies of a
        transition (common random numbers): with ``perturbation_epsilon=0`` every risk measure then
        gives exactly the expectation target
    :param clip_critic_actions: Clip the actions given to the critics (TD-target next actions, E-step
        samples, the influence point) to the action bounds, where the critics were trained (the
        replay buffer holds clipped actions); as the RAMU reference and Acme do
    :param kl_epsilon: E-step KL bound (temperature dual)
    :param action_penalty_epsilon: KL bound of the action-penalty E-step (its own temperature)
    :param kl_mean_epsilon: M-step KL bound on the mean, per action dimension
    :param kl_std_epsilon: M-step KL bound on the std, per action dimension
    :param kl_per_dim_total: Divide ``kl_mean_epsilon`` and ``kl_std_epsilon`` by the action dimension
        (the bounds then hold for the KL summed over dimensions, as in the RAMU reference);
        ``False`` applies them to each dimension (Acme)
    :param init_dual_kl_mean: Initial value of the M-step mean-KL dual (softplus space)
    :param init_dual_kl_std: Initial value of the M-step std-KL dual
    :param init_temperature: Initial E-step temperatures (warm start of the first solve)
    :param dual_lr: Adam learning rate of the M-step KL duals
    :param max_grad_norm: Clip the global norm of the actor's (M-step) gradient to this value, as the
        RAMU reference does (its ``max_grad_norm``, 0.5, clips the policy gradient only; the paper is
        silent); ``None``: no clipping
    :param critic_max_grad_norm: The same for the critics' gradient (``None``, the RAMU reference:
        no clipping)
    :param influence_tau: Softmax temperature tau of the influence weights (Eq. 10)
    :param influence_iters: Fixed-point steps of the influence weights per update
    :param influence_normalize: Divide each state's influences by their sum before the softmax of Eq. 10,
        as the influence metric's source does (MacGlashan et al. 2022): the weights then depend on how
        the components' action gradients compare, not on their absolute size. ``False`` (the paper's
        Eq. 9-10 as written): the raw influences, whose size scales with the rewards and 1 / (1 - gamma)
    :param e_step: How the policy step combines the reward components. ``"composite"`` (the paper,
        Eq. 11 and 14): one E-step on the composite ``sum_i phi_i(s) Q_i``. ``"per_component"``: one
        E-step per component, each with its own temperature and the KL bound ``kl_epsilon``, and the
        M-step fits the mixture ``sum_i phi_i(s) q_i(a|s)`` of their improved distributions, as
        multi-objective MPO does (MO-MPO, Abdolmaleki et al. 2020, "A Distributional View on
        Multi-Objective Policy Optimization"): each component moves the policy by a bounded step
        weighted by phi, whatever the scale or curvature of its Q. With CRPO the cost mode's E-step
        is the cost's own; with the Lagrangian the M-step fits ``(reward mixture + lambda q_cost) /
        (1 + lambda)``, so lambda is the weight of the cost's improved distribution (``cost_e_step``
        gives the alternative)
    :param component_kl_epsilons: With ``e_step="per_component"``, the E-step KL bound of each reward
        component instead of ``kl_epsilon`` for all: a list (one per component) or a dict from component
        names to bounds (the others keep ``kl_epsilon``, or the dict's ``"*"`` entry, so that
        ``{"task": 0.1, "*": 0.01}`` states the same preference on every env with a ``task`` component;
        the cost's E-step keeps ``kl_epsilon``). In MO-MPO
        the relative sizes of these bounds are how a user states preferences between objectives: a
        component with a smaller bound moves the policy less per update, whatever the scale of its Q
        (Abdolmaleki et al. 2020, Sec. 4). ``None``: ``kl_epsilon`` for every component
    :param cost_e_step: With ``e_step="per_component"`` and ``safety="lagrangian"``, how the cost
        enters the policy step. ``"mixture"``: the cost has its own KL-bounded E-step (bound
        ``kl_epsilon``), mixed in with weight ``lambda / (1 + lambda)``; being KL-bounded, its pull
        towards lower cost does not depend on how much the cost-Q differs between the sampled actions.
        ``"penalty"``: no E-step of its own; each reward component's E-step ranks the actions by
        ``Q_i - lambda Q_c``, the Lagrangian of the composite E-step (the constrained MPO of the RWRL
        suite's paper, Dulac-Arnold et al. 2021) taken per component, so the pull scales with lambda
        and with the cost-Q's differences, as it does with ``e_step="composite"``. ``"hinge"``: as
        ``"penalty"``, on the part of the cost-Q above the discounted budget,
        ``Q_i - lambda max(0, Q_c - B)``: the penalty of the state-wise constraint ``Q_c(s, a) <= B``
        (Feasible Actor-Critic, Ma et al. 2021, with one multiplier for all states), so that an action
        whose cost value is within the budget is not pushed however large lambda is (measured: at the
        swing-up's rest the task critic hardly differs between actions, and any lambda above about 0.1
        turns ``"penalty"``'s whole policy step towards lower cost: ``scripts/inspect_influence.py
        --lambda-response``)
    :param constraint_states: Where the constraint's cost estimate (the CRPO switch, the Lagrangian's
        violation) is taken. ``"replay"`` (Eq. 14 and the RAMU reference): the mean cost-Q over the
        update's replay batch and its sampled actions. ``"recent"``: the mean ``Q_c(s, pi(s))`` (Eq. 13's
        ``Q_C(s, pi(s))``, at the policy's mean action) over ``batch_size`` states drawn from the newest
        ``constraint_window`` transitions, the states the policy visits now: a replay batch is mostly
        older states the policy has left, whose costs keep the estimate above the budget long after
        the policy's own episodes are within it. ``"episodes"``: no critic at all, the mean cost of the
        last ``constraint_episodes`` finished training episodes, on the critic's scale
        ``(C / cost_horizon) / (1 - gamma)`` so that it compares with the discounted budget as the
        episodes' cost compares with B (and the PID gains mean the same); the episodic cost of recent
        on-policy data that the PID Lagrangian of Stooke et al. 2020 is defined on. Before the first
        episode has finished the estimate is the budget (no violation either way). Measured on the
        cartpole (docs/rest_trap.md): the risk-averse cost critic's ``Q_c(s, pi(s))`` was 13.8 on the
        states of a policy whose episodes cost 0, and above the budget for most of the steps where
        every training episode cost less than 100, so the multiplier held a policy within budget at
        the rest
    :param constraint_episodes: How many of the newest finished training episodes
        ``constraint_states="episodes"`` averages (at most ``stats_window_size``)
    :param constraint_window: How many of the newest transitions ``constraint_states="recent"`` draws
        from (10 episodes of 1000 steps by default)
    :param safety: ``"crpo"`` (switch the E-step to minimizing cost while the estimate exceeds the
        budget), ``"lagrangian"`` (E-step on ``Q_r - lambda Q_c`` with a learned multiplier) or
        ``None`` (unconstrained; the cost critic is still trained and logged)
    :param cost_limit: Per-episode cost budget B (>= 0), converted to the discounted scale (see above)
    :param cost_horizon: Episode length T used for that conversion
    :param reward_risks: One risk spec per reward component (``"cvar_0.5"``, ``"wang_0.75"``,
        ``"expectation"``, ...). ``None``: the env's ``reward_risks`` attribute when it exposes one,
        else ``"expectation"`` for each component; a single string applies to all components; a list
        must have one entry per component
    :param cost_risk: Risk spec of the cost head. Default ``"cvar_0.1"``: strongly risk-averse (the
        paper only says "strongly risk-averse"); for the cost the highest sampled costs rank worst, so
        with n = 5 this takes the largest of the 5 perturbed cost targets
    :param weighting: ``"influence"`` (state-dependent weights of Eq. 9-10) or ``"fixed"``
    :param fixed_weights: Weights of ``weighting="fixed"``, normalized to sum to 1: a list (one per
        component) or, as ``component_kl_epsilons``, a dict from component names to weights (the others
        get 1, or the dict's ``"*"`` entry: ``{"task": 1.0, "*": 0.0}`` puts all the weight on the
        ``task`` component of any env that has one); ``None`` means equal weights
    :param use_vector_reward: Read ``info["vector_reward"]`` as the reward components; ``False`` makes
        the scalar reward the single component
    :param robust: Risk-aware targets over perturbed next states; ``False`` gives the plain TD target
        with the real next state (MPO, CRPO, VD-Safe)
    :param lagrangian_lr: Adam learning rate of the Lagrange multiplier (``safety="lagrangian"``)
    :param lagrangian_pid: ``(K_P, K_I, K_D)``: with ``safety="lagrangian"``, the multiplier is set by
        the PID Lagrangian of Stooke et al. 2020 (``sb3_mpac.common.safety.pid_multiplier``) from the
        cost estimate of each update, instead of by Adam on the multiplier loss (``lagrangian_lr`` is
        then unused). The integral term alone is a plain Lagrangian; the proportional term answers the
        current violation and lets go as soon as the estimate is under the budget. The gains are in
        multiplier units per unit of discounted cost (the budget is ``discounted_budget``, 10 for the
        RWRL tasks), ``K_I`` per update. As with Adam, each policy step uses the multiplier set from
        the previous update's estimate. That estimate is one batch's critic value, not Stooke et al.'s
        measured episode cost: ``K_P`` passes its batch-to-batch noise into lambda, and ``K_D > 0``
        would answer the noise too (its positive part has a positive mean). ``None``: the plain
        Lagrangian
    :param lagrangian_pid_clip: With ``lagrangian_pid``, the PID integral takes the violation clipped to
        ``[-c, c]`` (anti-windup, in the estimate's units: 10 is one discounted budget on the RWRL
        tasks); ``None``: not clipped. Measured on the cartpole with ``constraint_states="episodes"``:
        the first 13 training episodes cost 450-930, a violation of up to 83 against at most -10 below
        the budget, which an integral would take for tens of episodes to unwind (docs/rest_trap.md,
        screen 16)
    :param lagrange_multiplier_min: With ``safety="lagrangian"``, a floor on the multiplier the policy
        steps use (the controller itself, Adam's parameter or the PID state, is not changed): lambda is
        ``max(lagrange_multiplier_min, lambda_controller)``. With ``cost_e_step="hinge"`` the penalty
        ``max(0, Q_c - B)`` is the exact (l1) penalty of the state-wise constraint ``Q_c(s, a) <= B``: any
        multiplier above the constraint's own gives the constrained optimum (Nocedal and Wright 2006,
        "Numerical Optimization", Sec. 17.2), so a floor keeps the constraint enforced while the
        controller's estimate lags the policy (measured: docs/rest_trap.md, screens 20-21 and candidate
        7). With ``"penalty"`` or ``"mixture"`` a floor pushes every state towards lower cost. ``0``: no
        floor
    :param normalize_values: Each critic head fits its values divided by the running std of its
        discounted returns (``sb3_mpac.common.value_scale``; the RAMU reference scales its critics so),
        the final layer rescaled so that Q-values do not jump when the scale changes. The paper is
        silent; ``False`` fits raw values
    :param q_bound_tolerance: Divergence guard (``sb3_mpac.common.guard``): training stops with a
        ``DivergenceError`` naming the update, the head and the value when a loss is non-finite or a TD
        target leaves the interval its rewards allow, widened by this fraction of its width on each side
        (1.0: for costs in [0, 1] and gamma 0.99, targets in [-100, 200]; a fit that is merely noisy stays
        inside, a diverging critic leaves it early: 0.1 stopped a healthy MPO run at -10.1). The per-step
        ranges come from the env's ``reward_range`` (scalar reward), ``vector_reward_range`` (one pair per
        component) and ``cost_range`` attributes where it declares them (the RWRL and toy envs do);
        ``None`` keeps only the non-finite check
    :param clip_td_targets: Clip each head's TD targets to the interval its declared rewards allow (the
        guard's interval without tolerance: for costs in [0, 1] and gamma 0.99, [0, 100]). The true values
        lie in it, so the clip can only bring a target closer to them; it stops an overestimate (the
        cost head's twin maximum, its CVaR) from compounding through gamma. Neither the paper nor the
        MPO / RAMU references clip; heads without a declared range are never clipped. The guard checks
        the targets before the clip
    :param cuda_graph: Capture one gradient update in a CUDA graph and replay it
        (``sb3_mpac.common.graphs``): needs a CUDA device and a constant learning rate; the
        optimizers become ``capturable``. Same computation as eager updates. Python numbers are
        baked into the graph: after changing a hyperparameter attribute (e.g. ``kl_epsilon``) on a
        trained model, call ``model.set_parameters(model.get_parameters())`` to capture again
    :param replay_buffer_kwargs: Keyword arguments of the replay buffer
    :param optimize_memory_usage: SB3's memory-efficient replay buffer variant
    :param policy_kwargs: Additional arguments of the policy (e.g. ``net_arch=[16, 16]``). With
        ``fused_kernels=True`` a CPU runs the no-grad critic and actor evaluations through fused C++
        kernels (built on first use; needs a C++ compiler and ninja): 2-16% faster updates measured,
        the results equal eager PyTorch's to float rounding. Off by default
    :param stats_window_size: Window size of the rollout logging (episodes)
    :param tensorboard_log: The log location for tensorboard (if None, no logging)
    :param verbose: Verbosity level: 0 no output, 1 info, 2 debug
    :param seed: Seed of the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    #: Seconds between progress reports inside a block of updates (progress bar, ``verbose >= 1``)
    progress_interval_s: float = 10.0
    policy: MPACPolicy
    actor: GaussianActor
    actor_target: GaussianActor
    critic: EnsembleCritic
    critic_target: EnsembleCritic
    replay_buffer: MultiObjectiveReplayBuffer

    @checked_keywords
    def __init__(
        self,
        policy: str | type[MPACPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 10_000,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 3000,
        gradient_steps: int = -1,
        n_critics: int = 2,
        n_perturbations: int = 5,
        perturbation_epsilon: float = 0.1,
        cost_perturbation_epsilon: float | None = None,
        n_action_samples: int = 20,
        e_step_critic: str = "online",
        td_policy: str = "target",
        target_action_samples: int = 1,
        cost_target_action: str = "sampled",
        shared_target_noise: bool = True,
        clip_critic_actions: bool = True,
        kl_epsilon: float = 0.1,
        action_penalty_epsilon: float = 1e-3,
        kl_mean_epsilon: float = 0.01,
        kl_std_epsilon: float = 1e-5,
        kl_per_dim_total: bool = True,
        init_dual_kl_mean: float = 10.0,
        init_dual_kl_std: float = 100.0,
        init_temperature: float = 1.0,
        dual_lr: float = 0.01,
        max_grad_norm: float | None = 0.5,
        critic_max_grad_norm: float | None = None,
        influence_tau: float = 0.1,
        influence_iters: int = 1,
        influence_normalize: bool = False,
        e_step: str = "composite",
        component_kl_epsilons: list[float] | dict[str, float] | None = None,
        cost_e_step: str = "mixture",
        constraint_states: str = "replay",
        constraint_window: int = 10_000,
        constraint_episodes: int = 10,
        safety: str | None = "crpo",
        cost_limit: float = 100.0,
        cost_horizon: int = 1000,
        reward_risks: str | list[str] | None = None,
        cost_risk: str = "cvar_0.1",
        weighting: str = "influence",
        fixed_weights: list[float] | dict[str, float] | None = None,
        use_vector_reward: bool = True,
        robust: bool = True,
        lagrangian_lr: float = 1e-3,
        lagrangian_pid: tuple[float, float, float] | list[float] | None = None,
        lagrangian_pid_clip: float | None = None,
        lagrange_multiplier_min: float = 0.0,
        target_update_interval: int = 1,
        actor_target_update_interval: int | None = None,
        normalize_values: bool = True,
        q_bound_tolerance: float | None = 1.0,
        clip_td_targets: bool = True,
        cuda_graph: bool = False,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        policy_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        for name, value in (("policy_kwargs", policy_kwargs), ("replay_buffer_kwargs", replay_buffer_kwargs)):
            if value is not None and not isinstance(value, dict):  # before SB3 reads them
                raise HyperparameterError(f"{name} must be a dict or None, got {value!r}")
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=None,
            replay_buffer_class=MultiObjectiveReplayBuffer,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            policy_kwargs=dict(policy_kwargs or {}),  # a copy: _setup_model adds n_heads and n_critics
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=None,
            support_multi_env=True,
        )
        self.n_critics = n_critics
        self.n_perturbations = n_perturbations
        self.perturbation_epsilon = perturbation_epsilon
        self.cost_perturbation_epsilon = cost_perturbation_epsilon
        self.n_action_samples = n_action_samples
        self.e_step_critic = e_step_critic
        self.td_policy = td_policy
        self.target_action_samples = target_action_samples
        self.cost_target_action = cost_target_action
        self.shared_target_noise = shared_target_noise
        self.clip_critic_actions = clip_critic_actions
        self.kl_epsilon = kl_epsilon
        self.action_penalty_epsilon = action_penalty_epsilon
        self.kl_mean_epsilon = kl_mean_epsilon
        self.kl_std_epsilon = kl_std_epsilon
        self.kl_per_dim_total = kl_per_dim_total
        self.init_dual_kl_mean = init_dual_kl_mean
        self.init_dual_kl_std = init_dual_kl_std
        self.init_temperature = init_temperature
        self.dual_lr = dual_lr
        self.max_grad_norm = max_grad_norm
        self.critic_max_grad_norm = critic_max_grad_norm
        self.influence_tau = influence_tau
        self.influence_iters = influence_iters
        self.influence_normalize = influence_normalize
        self.e_step = e_step
        self.component_kl_epsilons = component_kl_epsilons
        self.cost_e_step = cost_e_step
        self.constraint_states = constraint_states
        self.constraint_window = constraint_window
        self.constraint_episodes = constraint_episodes
        self.safety = safety
        self.cost_limit = cost_limit
        self.cost_horizon = cost_horizon
        self.reward_risks = reward_risks
        self.cost_risk = cost_risk
        self.weighting = weighting
        self.fixed_weights = fixed_weights
        self.use_vector_reward = use_vector_reward
        self.robust = robust
        self.lagrangian_lr = lagrangian_lr
        self.lagrangian_pid = lagrangian_pid
        self.lagrangian_pid_clip = lagrangian_pid_clip
        self.lagrange_multiplier_min = lagrange_multiplier_min
        self.q_bound_tolerance = q_bound_tolerance
        self.clip_td_targets = clip_td_targets
        self.normalize_values = normalize_values
        # Running statistics of the returns (normalize_values); saved, and kept when a model is loaded
        self._value_scale: ValueScale | None = None
        self._value_scale_pos = 0
        self.target_update_interval = target_update_interval
        self.actor_target_update_interval = actor_target_update_interval
        self.cuda_graph = cuda_graph
        self._captured_update: CapturedStep | None = None
        self._warned_missing: set[str] = set()
        self._progress_bar: ProgressBarCallback | None = None
        #: Saved with the model: load() checks that a zip is read by the class that wrote it
        self.algorithm_name = type(self).__name__
        self.ep_cost_buffer: deque | None = None
        self._ep_cost_running: np.ndarray | None = None
        # Resolved at construction when an env is given; restored from the zip on load
        self.component_risks: list[str] | None = None
        self.component_names: list[str] | None = None
        check_hyperparameters(self)
        if self.env is not None:
            check_action_space(self)
            self.component_risks, self.component_names = resolve_components(self)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if self.component_risks is None:
            # Only possible when the model was created without an env and without a saved state
            raise ValueError("MPAC needs an env (or a saved model) to know its reward components")
        m = len(self.component_risks)
        # The per-component E-steps' KL bounds (checked here, where the components' names are known)
        self._component_epsilons = per_component(
            "component_kl_epsilons", self.component_kl_epsilons, self.component_names, self.kl_epsilon
        )
        buffer_class = self.replay_buffer_class
        if buffer_class is None or not issubclass(buffer_class, MultiObjectiveReplayBuffer):
            raise ValueError(
                f"MPAC needs a MultiObjectiveReplayBuffer (subclass), got {self.replay_buffer_class!r}"
            )
        given_dim = self.replay_buffer_kwargs.get("reward_dim", m)
        if given_dim != m:
            raise ValueError(
                f"replay_buffer_kwargs reward_dim={given_dim} but {m} reward components are configured"
            )
        self.replay_buffer_kwargs.update(
            reward_dim=m,
            use_vector_reward=self.use_vector_reward,
            warn_missing=False,  # (MPAC warns itself)
        )
        self.policy_kwargs.update(n_heads=m + 1, n_critics=self.n_critics)
        super()._setup_model()
        self._create_aliases()
        if self.policy.fused_kernels and self.device.type != "cpu":
            raise ValueError(
                f"policy_kwargs fused_kernels=True runs CPU kernels, but the device is {self.device}; "
                "use cuda_graph=True on a GPU instead"
            )

        device, action_dim = self.device, int(np.prod(self.action_space.shape))
        # E-step temperatures (solved in closed form every update, warm-started) as device tensors:
        # one for the composite objective, or (per_component) one per reward head and one for the cost
        shape = (m + 1,) if self.e_step == "per_component" else ()
        self.temperature = th.full(shape, float(self.init_temperature), device=device)
        self.temperature_penalty = th.full((), float(self.init_temperature), device=device)
        # M-step KL duals per action dimension, in softplus space
        raw_mean, raw_std = inverse_softplus(self.init_dual_kl_mean), inverse_softplus(self.init_dual_kl_std)
        self.raw_dual_kl_mean = th.full((action_dim,), raw_mean, device=device)
        self.raw_dual_kl_std = th.full((action_dim,), raw_std, device=device)
        # The M-step bounds per action dimension (kl_per_dim_total: their sum over dimensions is bounded)
        divisor = action_dim if self.kl_per_dim_total else 1
        self._kl_bounds = (self.kl_mean_epsilon / divisor, self.kl_std_epsilon / divisor)
        self.raw_dual_kl_mean.requires_grad_(True)
        self.raw_dual_kl_std.requires_grad_(True)
        self.dual_optimizer = th.optim.Adam([self.raw_dual_kl_mean, self.raw_dual_kl_std], lr=self.dual_lr)
        # Lagrange multiplier lambda = softplus(raw), used when safety == "lagrangian"
        self.raw_lagrange_multiplier = th.zeros((), device=device, requires_grad=True)
        self.lagrange_optimizer = th.optim.Adam([self.raw_lagrange_multiplier], lr=self.lagrangian_lr)
        # or, with lagrangian_pid, the PID Lagrangian's state (integral, previous estimate, lambda)
        self.pid_state = pid_initial_state(device)
        gains = self.lagrangian_pid
        self._pid_gains = None if gains is None else tuple(float(g) for g in gains)

        # Constants of the update, on the device
        n_samples = self.n_perturbations if self.robust else 1
        specs = [*self.component_risks, self.cost_risk]
        self._risk_weights = risk_weights(specs, n_samples, device=device)
        self._higher_is_worse = th.tensor([False] * m + [True], device=device)
        if self.robust:  # the perturbation acts on the flattened observation
            obs_dim = get_flattened_obs_dim(self.observation_space)
            check_epsilon(self.perturbation_epsilon, obs_dim)
            if self.cost_perturbation_epsilon is not None:
                check_epsilon(self.cost_perturbation_epsilon, obs_dim)
        self._fixed_phi = None
        if self.weighting == "fixed":
            weights = self.fixed_weights
            if weights is None or isinstance(weights, Mapping):  # (by name: resolved to one per component)
                weights = per_component("fixed_weights", weights, self.component_names, 1.0, allow_zero=True)
            self._fixed_phi = fixed_weights(weights, m, device=device)
        self.cost_budget = discounted_budget(self.cost_limit, self.cost_horizon, self.gamma)
        warn_cost_horizon(self)
        # constraint_states="episodes": the recent episodes' cost, set before each train() call
        self._episode_cost_estimate = th.tensor(self.cost_budget, device=device)
        ranges, self._bound_sources = declared_ranges(self)
        # Where the clip or the guard uses a declared range, every stored value is checked against it
        uses_ranges = self.clip_td_targets or self.q_bound_tolerance is not None
        self._checked_ranges = checked_ranges(ranges) if uses_ranges else None
        guard_bounds = target_bounds(ranges, self.gamma, self.q_bound_tolerance)
        self._target_bounds = th.tensor(guard_bounds, device=device)
        # The interval the rewards allow, no tolerance (infinite where no range is declared; no clip at
        # all when no head has a declared range)
        self._clip_bounds = None
        if self.clip_td_targets and any(r is not None for r in ranges):
            self._clip_bounds = th.tensor(target_bounds(ranges, self.gamma, 0.0), device=device).unsqueeze(2)
        if self.normalize_values and self._value_scale is None:
            self._value_scale = ValueScale(m + 1)
        self._value_scale_pos = 0
        self._stat_names = self._make_stat_names()
        self._configure_capture()

    def _optimizers(self) -> list[th.optim.Optimizer]:
        return [self.actor.optimizer, self.critic.optimizer, self.dual_optimizer, self.lagrange_optimizer]

    def _configure_capture(self) -> None:
        """Set up (or switch off) the CUDA graph of ``cuda_graph``; also after loading parameters."""
        self._captured_update = None
        if self.cuda_graph:
            if self.device.type != "cuda":
                raise ValueError(
                    f"cuda_graph=True needs a CUDA device, got device {self.device}; to continue a "
                    "saved model on this device load it with custom_objects={'cuda_graph': False}"
                )
            rates = {float(self.lr_schedule(progress)) for progress in (1.0, 0.75, 0.5, 0.25, 0.0)}
            if len(rates) > 1:
                raise ValueError(
                    "cuda_graph=True needs a constant learning_rate (it is baked into the graph), got "
                    f"a schedule with values {sorted(rates)}"
                )
            self._captured_update = CapturedStep(self._update_from_tensors)
        # Optimizer state stays where the graph can update it (or back to the default when off)
        for optimizer in self._optimizers():
            for group in optimizer.param_groups:
                group["capturable"] = self.cuda_graph
            if self.cuda_graph:  # step counters of an eagerly trained, loaded model live on the CPU
                for state in optimizer.state.values():
                    if isinstance(state.get("step"), th.Tensor):
                        state["step"] = state["step"].to(self.device)

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        # Loaded optimizer states are new tensors (and carry the saved capturable flags): capture again
        super().set_parameters(*args, **kwargs)
        self._configure_capture()

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    def _make_stat_names(self) -> list[str]:
        assert self.component_names is not None
        names = ["critic_loss", *[f"critic_loss_{name}" for name in self.component_names], "critic_loss_cost"]
        names += ["actor_loss", "temperature", "temperature_penalty", "dual_kl_mean", "dual_kl_std"]
        names += ["kl_mean", "kl_std", "policy_std", "cost_estimate"]
        if self.safety == "crpo":
            names.append("cost_mode_fraction")
        elif self.safety == "lagrangian":
            names.append("lagrange_multiplier")
            if self.cost_e_step == "hinge":
                names.append("cost_over_budget_fraction")
        if self.e_step == "per_component":  # each E-step's own temperature
            names += [f"temperature_{name}" for name in [*self.component_names, "cost"]]
        names += [f"phi_{name}" for name in self.component_names]
        names += [f"q_{name}_mean" for name in [*self.component_names, "cost"]]
        return names

    def _twin_reduce(self, q: th.Tensor) -> th.Tensor:
        """``(H, n_critics, ...)`` -> ``(H, ...)``: twin min for the reward heads, twin max for the cost."""
        return th.cat([q[:-1].amin(dim=1), q[-1:].amax(dim=1)], dim=0)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        self._refresh_value_scale()
        if self.constraint_states == "episodes":
            self._episode_cost_estimate.fill_(self.recent_episode_cost())
        block: list[th.Tensor] = []  # every update's statistics (the guard's entries last)
        n_stats, first = len(self._stat_names), self._n_updates
        progress = BlockProgress(self, gradient_steps)
        for _ in range(gradient_steps):
            with record_function("mpac/sample"):
                data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
                noise = self._draw_noise(data.actions.shape[0])
            if self._captured_update is not None:
                stats = self._captured_update(*self._as_tensors(data), *noise)
            else:
                stats = self._update(data, noise)
            block.append(stats)
            self._n_updates += 1  # counted per update: an interrupted block leaves the true count
            self._periodic_target_updates(self._n_updates)
            progress.step()
        progress.close()
        if not block:
            return
        # The only host synchronisation of train(): one copy of the statistics and the guard's verdict
        stacked = th.stack(block)
        verdict = divergence_verdict(stacked, n_stats, self._target_bounds)
        values = th.cat([stacked[:, :n_stats].mean(dim=0), verdict]).tolist()
        bad_update = int(values[n_stats])
        if bad_update >= 0:
            self._n_updates = first + bad_update
            raise divergence_error(self, values[n_stats + 1 :])
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/cost_budget", self.cost_budget)
        for name, value in zip(self._stat_names, values[:n_stats], strict=True):
            self.logger.record(f"train/{name}", value)

    def _refresh_value_scale(self) -> None:
        """Add the transitions collected since the last call to the return statistics; rescale the critics."""
        buffer = self.replay_buffer
        if self._value_scale is None or not isinstance(buffer, MultiObjectiveReplayBuffer):
            return
        start, end = self._value_scale_pos, buffer.pos
        self._value_scale_pos = end
        if end >= start:
            rows = np.arange(start, end)
        else:  # the buffer wrapped around
            rows = np.concatenate([np.arange(start, buffer.buffer_size), np.arange(0, end)])
        if rows.size == 0:
            return
        rewards = np.concatenate([buffer.vector_rewards[rows], buffer.costs[rows][..., None]], axis=2)
        returns = discounted_returns(rewards, buffer.dones[rows] > 0, self.gamma)  # (T, n_envs, H)
        self._value_scale.update(returns.reshape(-1, rewards.shape[2]))
        scale = np.repeat(self._value_scale.scale, self.n_critics)  # per ensemble member
        new = th.as_tensor(scale, dtype=self.critic.output_scale.dtype, device=self.device)
        for critic in (self.critic, self.critic_target):
            critic.rescale_outputs(new)

    def _draw_noise(self, batch: int) -> UpdateNoise:
        """The random numbers of one update on ``batch`` transitions (see :class:`UpdateNoise`)."""
        n = self.n_perturbations if self.robust else 0
        obs_dim, action_dim, device = self.critic.obs_dim, self.actor.action_dim, self.device
        copies = 1 if self.shared_target_noise else max(n, 1)
        if self.constraint_states == "recent" and self.safety is not None:
            constraint_obs = self.replay_buffer.recent_observations(  # type: ignore[union-attr]
                batch, self.constraint_window, env=self._vec_normalize_env
            ).reshape(batch, -1)
        else:
            constraint_obs = th.empty((0, obs_dim), device=device)
        return UpdateNoise(
            perturbation=th.rand((n, batch, obs_dim), device=device),
            target_action=th.randn((self.target_action_samples, copies * batch, action_dim), device=device),
            e_step=th.randn((self.n_action_samples, batch, action_dim), device=device),
            constraint_obs=constraint_obs,
        )

    @staticmethod
    def _as_tensors(data: MultiObjectiveReplayBufferSamples) -> tuple[th.Tensor, ...]:
        if not all(isinstance(value, th.Tensor) for value in data):
            raise ValueError("cuda_graph=True needs tensor observations (no dict observation spaces)")
        return tuple(data)

    def _update_from_tensors(self, *tensors: th.Tensor) -> th.Tensor:
        """:meth:`_update` on the flat tensors of a sample and its noise (what the CUDA graph captures)."""
        n_fields = len(MultiObjectiveReplayBufferSamples._fields)
        data = MultiObjectiveReplayBufferSamples(*tensors[:n_fields])
        return self._update(data, UpdateNoise(*tensors[n_fields:]))

    def _update(self, data: MultiObjectiveReplayBufferSamples, noise: UpdateNoise) -> th.Tensor:
        """
        One gradient update (Algorithm 1, lines 3-8) on a sample and its pre-drawn ``noise``; returns
        its statistics as one tensor.

        The phases are marked with ``record_function`` ranges ``mpac/<phase>`` (sample, targets,
        critic_step, influence, e_step, safety, m_step, ema) for ``torch.profiler`` and
        ``scripts/benchmark.py``.
        """
        with record_function("mpac/sample"):
            obs = self.policy.obs_features(data.observations)
            next_obs = self.policy.obs_features(data.next_observations)
        critic_losses, q_means, target_range = self._critic_step(obs, data, next_obs, noise)
        with record_function("mpac/influence"):
            phi = self._component_weights(obs)
        policy_stats = self._policy_step(obs, phi, noise.e_step, noise.constraint_obs)
        if self.target_update_interval == 1:  # (else train() updates the targets between updates)
            with record_function("mpac/ema"):
                self._polyak_update()
        # The statistics averaged over a block (named by _stat_names), then the guard's (target_range)
        return th.cat(
            [critic_losses.sum().view(1), critic_losses, policy_stats, phi.mean(dim=1), q_means, target_range]
        )

    def _periodic_target_updates(self, count: int) -> None:
        """After the ``count``-th update: the target updates that do not happen in every update."""
        interval = self.target_update_interval
        if interval > 1 and count % interval == 0:
            with record_function("mpac/ema"):
                self._polyak_update()
        copy_every = self.actor_target_update_interval
        if copy_every is not None and count % copy_every == 0:
            with th.no_grad(), record_function("mpac/ema"):
                th._foreach_copy_([*self.actor_target.parameters()], [*self.actor.parameters()])

    def _polyak_update(self) -> None:
        """
        Target networks ``<- (1 - tau) * target + tau * online`` (Algorithm 1, line 8): SB3's
        ``polyak_update`` arithmetic in two multi-tensor ops instead of two per parameter (on a GPU,
        two kernel launches instead of about 40).
        """
        targets, online = [*self.critic_target.parameters()], [*self.critic.parameters()]
        if self.actor_target_update_interval is None:  # (else train() copies the actor periodically)
            targets += [*self.actor_target.parameters()]
            online += [*self.actor.parameters()]
        with th.no_grad():
            th._foreach_mul_(targets, 1.0 - self.tau)
            th._foreach_add_(targets, online, alpha=self.tau)

    def _critic_actions(self, actions: th.Tensor) -> th.Tensor:
        """Actions as the critics see them: clipped to the normalized bounds with ``clip_critic_actions``."""
        return actions.clamp(-1.0, 1.0) if self.clip_critic_actions else actions

    def _td_targets(
        self, obs: th.Tensor, data: MultiObjectiveReplayBufferSamples, next_obs: th.Tensor, noise: UpdateNoise
    ) -> th.Tensor:
        """
        Risk-aware TD targets of all heads (Eq. 7, 8, 29), ``(H, B)``: for each of the n perturbed next
        states (the real one when not robust) the target critic's values, twin-reduced and averaged
        over K target-actor actions (E_{a' ~ pi}[Q(s', a')]; the cost head's at the mean action instead
        with ``cost_target_action="mean"``), then the head's risk measure over the n.
        """
        batch, k = obs.shape[0], self.target_action_samples
        cost_set = self.robust and self.cost_perturbation_epsilon is not None
        if self.robust:
            n, eps, eps_c = self.n_perturbations, self.perturbation_epsilon, self.cost_perturbation_epsilon
            next_states = perturb_next_states(obs, next_obs, n, eps, uniform=noise.perturbation)  # (n, B, d)
            if cost_set:  # the cost head's n next states: the same draws, its own eps_c -> (2n, B, d)
                cost_states = perturb_next_states(obs, next_obs, n, eps_c, uniform=noise.perturbation)
                next_states = th.cat([next_states, cost_states])
        else:
            next_states = next_obs.unsqueeze(0)
        n_samples = next_states.shape[0]
        flat = next_states.reshape(n_samples * batch, -1)
        action_noise = noise.target_action  # (K, n * B, A), or (K, B, A) shared by the n copies
        if action_noise.shape[1] == batch:  # shared: the same draws for every copy
            action_noise = action_noise.unsqueeze(1).expand(k, n_samples, batch, -1)
            action_noise = action_noise.reshape(k, n_samples * batch, -1)
        elif cost_set:  # one draw per reward-set copy: the cost set's copies take the same ones
            action_noise = action_noise.repeat(1, 2, 1)
        policy = self.actor if self.td_policy == "online" else self.actor_target
        mean, std = policy(flat)
        next_actions = mean + std * action_noise  # (K, n * B, A)
        if self.cost_target_action == "mean":  # one more action batch: the cost head's
            next_actions = th.cat([next_actions, mean.unsqueeze(0)])
        rows = next_actions.shape[0]
        next_actions = self._critic_actions(next_actions)
        # K (+ 1) action batches per state: row k * (n * B) + j goes with next state j
        q_next = self.critic_target.heads(flat, next_actions.reshape(rows * n_samples * batch, -1))
        q_next = self._twin_reduce(q_next).view(-1, rows, n_samples, batch)
        if self.cost_target_action == "mean":  # the reward heads' mean over the K sampled actions
            q_next = th.cat([q_next[:-1, :k].mean(dim=1), q_next[-1:, k]])  # (H, n, B)
        else:
            q_next = q_next.mean(dim=1)  # (H, n, B)
        if cost_set:  # the reward heads on the first n next states, the cost head on its own n
            q_next = th.cat([q_next[:-1, :n], q_next[-1:, n:]])
        rho = risk_aggregate(q_next, self._risk_weights, self._higher_is_worse)  # (H, B)
        rewards = th.cat([data.vector_rewards, data.costs], dim=1).T  # (H, B)
        return rewards + self.gamma * (1.0 - data.dones.T) * rho

    def _critic_step(
        self, obs: th.Tensor, data: MultiObjectiveReplayBufferSamples, next_obs: th.Tensor, noise: UpdateNoise
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """
        TD targets (:meth:`_td_targets`) for all heads and one critic step: the per-head losses (H,), the
        per-head mean Q over the batch (H,), and the targets' per-head minima and maxima (2H,).
        """
        with th.no_grad(), record_function("mpac/targets"):
            targets = self._td_targets(obs, data, next_obs, noise)
            target_range = th.cat([targets.amin(dim=1), targets.amax(dim=1)])  # (what the guard checks)
            if self._clip_bounds is not None:
                targets = targets.clamp(self._clip_bounds[0], self._clip_bounds[1])
        with record_function("mpac/critic_step"):
            q = self.critic.heads(obs, data.actions)  # (H, n_critics, B)
            # In the heads' own units (normalize_values; the scales are 1 otherwise)
            scale = self.critic.output_scale.view(q.shape[0], q.shape[1], 1)
            head_losses = 0.5 * ((q - targets.unsqueeze(1)) / scale).pow(2).mean(dim=2).sum(dim=1)
            q_means = q.detach().mean(dim=(1, 2))
            self.critic.optimizer.zero_grad(set_to_none=True)
            head_losses.sum().backward()
            if self.critic_max_grad_norm is not None:
                th.nn.utils.clip_grad_norm_(self.critic.parameters(), self.critic_max_grad_norm)
            self.critic.optimizer.step()
        return head_losses.detach(), q_means, target_range

    def _component_weights(self, obs: th.Tensor, grads: th.Tensor | None = None) -> th.Tensor:
        """
        phi(s) of shape (m, B): influence weights (Eq. 9-10) or the fixed weights; ``grads``, the
        reward heads' action gradients at the policy's mean when the caller has them already.
        """
        m, batch = self._risk_weights.shape[0] - 1, obs.shape[0]
        if self._fixed_phi is not None:
            return self._fixed_phi.unsqueeze(1).expand(m, batch)
        if m == 1:
            return th.ones(1, batch, device=obs.device)
        if grads is None:
            with th.no_grad():
                mean = self._critic_actions(self.actor(obs)[0])
            grads = per_head_action_grads(self._reward_heads, obs, mean, m)
        tau, iters = self.influence_tau, self.influence_iters
        return influence_weights(grads, tau, iters, normalize=self.influence_normalize)

    def _reward_heads(self, states: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Q_i(s, a_i) of the m reward heads (twin minimum), ``(m, B)``, from actions ``(m, B, A)``."""
        m, n_c = self._risk_weights.shape[0] - 1, self.n_critics
        rows = actions.shape[1:]
        per_member = actions.unsqueeze(1).expand(m, n_c, *rows).reshape(m * n_c, *rows)
        return self.critic(states, per_member, n_members=m * n_c).view(m, n_c, -1).amin(dim=1)

    def component_influence(self, observation: np.ndarray | dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """
        What the reward composite of the policy step (Eq. 11) is made of at some states: for each reward
        component i (the order of ``component_names``) the weight phi_i(s) (Eq. 9-10; the fixed weights
        with ``weighting="fixed"``, 1 with one reward component), the action-gradient norm
        ||grad_a Q_i(s, a)||_2 that the influence I_i(s) = phi_i(s) ||grad_a Q_i|| is computed from, and
        the head's value Q_i(s, a) (twin minimum), all at a = the policy's mean action, clipped as the
        critics see it. (Where CRPO's switch is in cost mode, the policy step minimizes the cost instead.)
        Works under ``th.no_grad()`` and ``th.inference_mode()``; leaves no gradients on the networks.

        :param observation: one observation or a batch of them, as for ``predict``
        :return: ``{"phi": ..., "grad_norm": ..., "q": ...}``, each a new ``(B, m)`` array
        """
        self.policy.set_training_mode(False)
        m = self._risk_weights.shape[0] - 1
        with th.inference_mode(False):
            obs_tensor, _ = self.policy.obs_to_tensor(observation)
            with th.no_grad():
                obs = self.policy.obs_features(obs_tensor)
                mean = self._critic_actions(self.actor(obs)[0])
                q = self._reward_heads(obs, mean.expand(m, *mean.shape))
            grads = per_head_action_grads(self._reward_heads, obs, mean, m)
            phi = self._component_weights(obs, grads)
        parts = {"phi": phi, "grad_norm": th.linalg.vector_norm(grads, dim=-1), "q": q}
        return {key: value.detach().T.cpu().numpy().copy() for key, value in parts.items()}

    def lagrange_multiplier(self) -> th.Tensor:
        """The Lagrange multiplier the next policy step uses (``safety="lagrangian"``), detached: the
        PID Lagrangian's (``lagrangian_pid``) or ``softplus`` of the learned parameter, at least
        ``lagrange_multiplier_min`` (the floor applies to the value used, not to the controller's state)."""
        if self._pid_gains is not None:  # a copy: the update overwrites pid_state in place
            value = self.pid_state[PID_MULTIPLIER].clone()
        else:
            value = multiplier_value(self.raw_lagrange_multiplier).detach()
        return value.clamp(min=self.lagrange_multiplier_min)

    def recent_episode_cost(self) -> float:
        """
        ``constraint_states="episodes"``'s estimate: the mean cost of the last ``constraint_episodes``
        finished training episodes on the discounted budget's scale, ``(C / cost_horizon) / (1 - gamma)``
        (the budget itself while no episode has finished).
        """
        costs = list(self.ep_cost_buffer or [])[-self.constraint_episodes :]
        if not costs:
            return float(self.cost_budget)
        return float(np.mean(costs)) / self.cost_horizon / (1.0 - self.gamma)

    def _constraint_estimate(self, q_cost: th.Tensor, constraint_obs: th.Tensor) -> th.Tensor:
        """
        The cost estimate the constraint compares with the budget: the recent episodes' cost
        (``constraint_states="episodes"``), the mean of ``q_cost`` (the replay batch's sampled actions)
        or, with recent states given, ``Q_c(s, pi(s))`` averaged over them.
        """
        if self.constraint_states == "episodes":
            return self._episode_cost_estimate.clone()
        if constraint_obs.shape[0] == 0:
            return q_cost.mean()
        return self.mean_action_cost(self.policy.obs_features(constraint_obs)).mean()

    def mean_action_cost(self, states: th.Tensor) -> th.Tensor:
        """
        ``Q_c(s, pi(s))`` at each state (the policy's mean action; the twins reduced as the policy step
        reduces them, the critic it scores with): what ``constraint_states="recent"`` averages.

        :param states: observation features ``(B, obs_dim)`` (``policy.obs_features``)
        :return: ``(B,)``
        """
        mean = self._critic_actions(self.actor(states)[0])
        critic = self.critic if self.e_step_critic == "online" else self.critic_target
        return self._twin_reduce(critic.heads(states, mean))[-1]

    def _policy_step(
        self, obs: th.Tensor, phi: th.Tensor, e_step_noise: th.Tensor, constraint_obs: th.Tensor
    ) -> th.Tensor:
        """E-step on the composite (or safe) objective and the M-step with KL duals (App. D.4)."""
        batch, n_actions = obs.shape[0], self.n_action_samples
        with th.no_grad(), record_function("mpac/e_step"):
            mean_t, std_t = self.actor_target(obs)
            actions = mean_t + std_t * e_step_noise  # (N, B, A)
            critic = self.critic if self.e_step_critic == "online" else self.critic_target
            q = critic.heads(obs, self._critic_actions(actions).reshape(n_actions * batch, -1))
            q = self._twin_reduce(q).view(-1, n_actions, batch)  # (H, N, B)
            q_reward, q_cost = composite_q(q[:-1], phi), q[-1]  # Eq. 11; (N, B) each
        with th.no_grad(), record_function("mpac/safety"):
            cost_estimate = self._constraint_estimate(q_cost, constraint_obs)
            safety_stat, use_cost, multiplier = [], None, None
            if self.safety == "crpo":
                use_cost = crpo_use_cost(cost_estimate, self.cost_budget)
                safety_stat = [use_cost.float()]
            elif self.safety == "lagrangian":
                multiplier = self.lagrange_multiplier()
                safety_stat = [multiplier]
                if self.cost_e_step == "hinge":  # where the penalty acts: sampled actions over the budget
                    safety_stat.append((q_cost > self.cost_budget).float().mean())
        with th.no_grad(), record_function("mpac/e_step"):
            # The actor works in the normalized box; float bounds take action_penalty's scalar path,
            # which neither builds bound tensors nor reads any value back to the host
            penalty = action_penalty(actions, -1.0, 1.0)
            if self.e_step == "per_component":
                weights = self._per_component_weights(q, phi, penalty, use_cost, multiplier)
            else:
                objective = self._safe_objective(q_reward, q_cost, use_cost, multiplier)
                # Both E-step temperatures (objective, action penalty) in one solve
                temperatures = solve_temperatures(
                    th.stack([objective, penalty]),
                    (self.kl_epsilon, self.action_penalty_epsilon),
                    th.stack([self.temperature, self.temperature_penalty]),
                )
                self.temperature.copy_(temperatures[0])
                self.temperature_penalty.copy_(temperatures[1])
                weights = e_step_weights(objective, self.temperature)
            weights_penalty = e_step_weights(penalty, self.temperature_penalty)

        with record_function("mpac/m_step"):
            mean, std = self.actor(obs)
            # Both E-steps' weights in one decoupled weighted-likelihood fit (App. D.4)
            nll = mstep_nll(actions, weights + weights_penalty, mean, std, mean_t, std_t)
            kl_mean, kl_std = decoupled_kl(mean_t, std_t, mean, std)  # (B, A), per-dimension constraints
            actor_loss = nll + kl_penalty(self.raw_dual_kl_mean, kl_mean)
            actor_loss = actor_loss + kl_penalty(self.raw_dual_kl_std, kl_std)
            bound_mean, bound_std = self._kl_bounds
            dual_loss = kl_dual_loss(self.raw_dual_kl_mean, kl_mean, bound_mean) + kl_dual_loss(
                self.raw_dual_kl_std, kl_std, bound_std
            )
            self.actor.optimizer.zero_grad(set_to_none=True)
            self.dual_optimizer.zero_grad(set_to_none=True)
            (actor_loss + dual_loss).backward()
            if self.max_grad_norm is not None:
                th.nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            self.actor.optimizer.step()
            self.dual_optimizer.step()
            if self.safety == "lagrangian" and self._pid_gains is not None:
                pid = pid_multiplier(
                    self.pid_state, cost_estimate, self.cost_budget, self._pid_gains, self.lagrangian_pid_clip
                )
                self.pid_state.copy_(pid)
            elif self.safety == "lagrangian":
                self.lagrange_optimizer.zero_grad(set_to_none=True)
                multiplier_loss(self.raw_lagrange_multiplier, cost_estimate, self.cost_budget).backward()
                self.lagrange_optimizer.step()
        scalars = [
            actor_loss.detach(),
            self._temperature_in_use(),
            self.temperature_penalty,
            dual_value(self.raw_dual_kl_mean).detach().mean(),
            dual_value(self.raw_dual_kl_std).detach().mean(),
            kl_mean.detach().mean(),
            kl_std.detach().mean(),
            std.detach().mean(),  # the online policy's std on the batch: what beta_Sigma holds back
            cost_estimate,
            *safety_stat,
        ]
        if self.e_step == "per_component":
            scalars += list(self.temperature.unbind())
        return th.stack(scalars)

    def _cost_e_step_in_use(self) -> bool:
        """Whether ``e_step="per_component"`` solves (and uses) the cost's own E-step: not with the
        Lagrangian's ``cost_e_step="penalty"`` or ``"hinge"``, whose reward heads rank by the Lagrangian."""
        return not (self.safety == "lagrangian" and self.cost_e_step in ("penalty", "hinge"))

    def _temperature_in_use(self) -> th.Tensor:
        """``train/temperature``: the composite E-step's temperature, or the mean of the per-component
        E-steps' temperatures that the policy step uses (the cost's only where its E-step is solved)."""
        if self.e_step == "per_component" and not self._cost_e_step_in_use():
            return self.temperature[:-1].mean()
        return self.temperature.mean()

    def _penalized_cost(self, q_cost: th.Tensor) -> th.Tensor:
        """What the multiplier charges under ``cost_e_step="penalty"`` (the cost-Q) or ``"hinge"`` (its
        part above the discounted budget, :func:`~sb3_mpac.common.safety.hinge_cost`)."""
        return hinge_cost(q_cost, self.cost_budget) if self.cost_e_step == "hinge" else q_cost

    @staticmethod
    def _safe_objective(
        q_reward: th.Tensor, q_cost: th.Tensor, use_cost: th.Tensor | None, multiplier: th.Tensor | None
    ) -> th.Tensor:
        """The composite E-step's objective under the constraint: CRPO's switch (Eq. 14), the
        Lagrangian ``Q_r - lambda Q_c``, or ``Q_r`` unconstrained."""
        if use_cost is not None:
            return safe_objective(q_reward, q_cost, use_cost)
        if multiplier is not None:
            return lagrangian_objective(q_reward, q_cost, multiplier)
        return q_reward

    def _per_component_weights(
        self,
        q: th.Tensor,
        phi: th.Tensor,
        penalty: th.Tensor,
        use_cost: th.Tensor | None,
        multiplier: th.Tensor | None,
    ) -> th.Tensor:
        """
        E-step weights of ``e_step="per_component"`` (MO-MPO), ``(N, B)``: one KL-bounded E-step per
        reward head and one for the cost (``-Q_c``), each with its own temperature, all temperatures
        (and the action penalty's) in one solve; the reward heads' distributions mixed by ``phi(s)``.
        Under the Lagrangian the cost's distribution is mixed in with weight ``lambda / (1 + lambda)``
        (``cost_e_step="mixture"``) or each reward head ranks by ``Q_i - lambda Q_c`` (``"penalty"``)
        or ``Q_i - lambda max(0, Q_c - B)`` (``"hinge"``), neither of which solves the cost's own E-step.

        :param q: (H, N, B) twin-reduced values of the N sampled actions, cost head last
        :param phi: (m, B) component weights
        :param penalty: (N, B) action-penalty objective
        :param use_cost: CRPO's switch, or None
        :param multiplier: the Lagrange multiplier, or None
        """
        rewards = q[:-1]
        m = rewards.shape[0]
        cost_e_step = self._cost_e_step_in_use()
        if cost_e_step:
            objectives = th.cat([rewards, -q[-1:]], dim=0)  # (m + 1, N, B): rewards up, cost down
            bounds = (*self._component_epsilons, self.kl_epsilon)
        else:
            # each component's Lagrangian, Q_i - lambda Q_c (the rewards alone without a multiplier);
            # the cost's own E-step is not solved (its temperature keeps its last value)
            if multiplier is None:
                objectives = rewards
            else:
                objectives = rewards - multiplier * self._penalized_cost(q[-1:])
            bounds = self._component_epsilons
        n_obj = objectives.shape[0]
        temperatures = solve_temperatures(
            th.cat([objectives, penalty.unsqueeze(0)]),
            (*bounds, self.action_penalty_epsilon),
            th.cat([self.temperature[:n_obj], self.temperature_penalty.view(1)]),
        )
        self.temperature[:n_obj].copy_(temperatures[:n_obj])
        self.temperature_penalty.copy_(temperatures[n_obj])
        reward_weights = mixture_e_step_weights(objectives[:m], temperatures[:m], phi)
        if not cost_e_step:
            return reward_weights
        cost_weights = e_step_weights(objectives[-1], temperatures[n_obj - 1])
        if use_cost is not None:
            return th.where(use_cost, cost_weights, reward_weights)
        if multiplier is not None and self.cost_e_step == "mixture":
            return (reward_weights + multiplier * cost_weights) / (1.0 + multiplier)
        return reward_weights

    def learn(
        self: SelfMPAC,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfMPAC:
        """SB3's ``learn``; the TensorBoard run is named after the class by default (``MPO_1``, ...)."""
        try:
            return super().learn(
                total_timesteps=total_timesteps,
                callback=callback,
                log_interval=log_interval,
                tb_log_name=tb_log_name or type(self).__name__,
                reset_num_timesteps=reset_num_timesteps,
                progress_bar=progress_bar,
            )
        except KeyboardInterrupt:
            # Ctrl-C: close the progress bar before the interrupt goes on (the model stays usable:
            # every finished update is counted in _n_updates and can be saved)
            pbar = getattr(self._progress_bar, "pbar", None)
            if pbar is not None:
                pbar.close()
            raise

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, Any]:
        result = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callbacks = getattr(result[1], "callbacks", [result[1]])
        self._progress_bar = next((c for c in callbacks if isinstance(c, ProgressBarCallback)), None)
        if self.ep_cost_buffer is None or reset_num_timesteps:
            self.ep_cost_buffer = deque(maxlen=self._stats_window_size)
        if self._ep_cost_running is None or reset_num_timesteps or len(self._ep_cost_running) != self.n_envs:
            self._ep_cost_running = np.zeros(self.n_envs)
        warn_norm_reward(self)
        return result

    def _store_transition(self, replay_buffer: Any, *args: Any, **kwargs: Any) -> None:
        super()._store_transition(replay_buffer, *args, **kwargs)
        warn_missing_info(self, replay_buffer)
        check_declared_ranges(self, replay_buffer)

    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        """SB3's episode statistics plus the per-episode cost sum from ``info["cost"]``."""
        super()._update_info_buffer(infos, dones)
        if self._ep_cost_running is None or self.ep_cost_buffer is None:
            return
        for index, info in enumerate(infos):
            self._ep_cost_running[index] += float(info.get("cost", 0.0))
            if dones is not None and dones[index]:
                self.ep_cost_buffer.append(self._ep_cost_running[index])
                self._ep_cost_running[index] = 0.0

    def dump_logs(self) -> None:
        if self.ep_cost_buffer:
            self.logger.record("rollout/ep_cost_mean", safe_mean(list(self.ep_cost_buffer)))
        super().dump_logs()

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfMPAC], path: Any, env: GymEnv | None = None, *args: Any, **kwargs: Any
    ) -> SelfMPAC:
        """
        SB3's ``load``, after checking that ``path`` is a complete zip saved by this class: another
        file, a model of another algorithm (e.g. SB3's SAC) or of another sb3_mpac class (an ``MPAC``
        zip given to ``MPO.load``) is an error that says what the file holds and what was asked for.
        """
        check_saved_model(path, cls.__name__)
        load_keywords = ("device", "custom_objects", "print_system_info", "force_reset")
        hyperparams = {k: v for k, v in kwargs.items() if k not in load_keywords}
        check_names(f"{cls.__name__}.load", hyperparams, (*load_keywords, *cls.hyperparameter_names()))
        model = super().load(path, env, *args, **kwargs)
        if hyperparams:  # SB3 sets them as attributes, past __init__'s checks
            check_hyperparameters(model)
        model._fit_temperature_shape()
        return model

    def _fit_temperature_shape(self) -> None:
        """
        Give the loaded E-step temperature the shape this model's ``e_step`` needs: a zip saved with the
        composite E-step holds one temperature, ``e_step="per_component"`` needs one per reward head and
        the cost. Loading with another ``e_step`` warm-starts every new temperature at the saved mean.
        """
        m = len(self.component_risks)
        shape = th.Size((m + 1,) if self.e_step == "per_component" else ())
        if self.temperature.shape != shape:
            self.temperature = th.full(shape, float(self.temperature.mean()), device=self.device)

    @classmethod
    def hyperparameter_names(cls) -> tuple[str, ...]:
        """Every keyword argument of this class (a preset's own and the :class:`MPAC` ones it forwards)."""
        names: dict[str, None] = {}
        for klass in cls.__mro__:
            if "__init__" in vars(klass) and issubclass(klass, MPAC):
                names.update(dict.fromkeys(keyword_names(vars(klass)["__init__"])))
        return tuple(name for name in names if name not in ("policy", "env", "_init_setup_model"))

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        """
        SB3's ``load_replay_buffer``, refusing a buffer that does not fit this model (saved with another
        ``n_envs``, observation or action shape, or number of reward components) with an error naming
        both; the model keeps its current buffer then.
        """
        current = self.replay_buffer
        super().load_replay_buffer(path, truncate_last_traj)
        loaded = self.replay_buffer
        if current is None:
            return
        fields = ("n_envs", "obs_shape", "action_dim", "reward_dim")
        if not isinstance(loaded, MultiObjectiveReplayBuffer):
            wrong = [f"type {type(loaded).__name__} (expected MultiObjectiveReplayBuffer)"]
        else:
            wrong = [
                f"{name} {getattr(loaded, name)!r} (this model's: {getattr(current, name)!r})"
                for name in fields
                if getattr(loaded, name) != getattr(current, name)
            ]
        if wrong:
            self.replay_buffer = current
            raise IncompatibleBufferError(
                f"The replay buffer in {path} does not fit this model: it has {', '.join(wrong)}. Load it "
                "into a model with the env it was saved with (the same n_envs), or start without it"
            )

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "actor_target",
            "critic_target",
            "_episode_cost_estimate",
            "_ep_cost_running",
            "_risk_weights",
            "_higher_is_worse",
            "_fixed_phi",
            "_stat_names",
            "_target_bounds",
            "_bound_sources",
            "_clip_bounds",
            "_checked_ranges",
            "_kl_bounds",
            "_value_scale_pos",
            "_captured_update",
            "_warned_missing",
            "_progress_bar",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = [
            "policy",
            "actor.optimizer",
            "critic.optimizer",
            "dual_optimizer",
            "lagrange_optimizer",
        ]
        variables = [
            "temperature",
            "temperature_penalty",
            "raw_dual_kl_mean",
            "raw_dual_kl_std",
            "raw_lagrange_multiplier",
            "pid_state",
        ]
        return state_dicts, variables
