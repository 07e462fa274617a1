# MPAC (Sec. 4, App. D.4): vector reward with the env's Appendix G CVaR levels, influence weights,
# risk-aware targets over perturbed next states, CRPO on a risk-averse cost critic.
#
# RL Zoo hyperparameter file (scripts/train.py --algo mpac reads it); one entry per RWRL id, then
# the toy tasks SafePointMass-v0 and PointMass-v0 (sb3_mpac.envs.toy) for quick tries.
# Override any value from the command line, e.g. -params n_timesteps:50000 batch_size:64

CartpoleSwingup-RWRL:
  # Table 2 (shared by every method; the same 3 x 256 architecture for all, App. D.3)
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4        # actor and critic
  buffer_size: 1000000
  learning_starts: 10000       # initial environment batch
  batch_size: 256
  train_freq: 3000             # environment batch per iteration ...
  gradient_steps: -1           # ... then as many updates as env steps (1 per step: 3000)
  gamma: 0.99
  tau: 0.005                   # target-network EMA
  n_critics: 2
  n_action_samples: 20         # MPO: actions per state
  kl_epsilon: 0.1              # MPO: non-parametric (E-step) KL
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01        # MPO: beta_mu
  kl_std_epsilon: 1.0e-5       # MPO: beta_Sigma
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's Appendix G levels (cvar_0.5, cvar_0.3, cvar_0.1)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 100

WalkerWalk-RWRL:
  # Table 2 (shared by every method; the same 3 x 256 architecture for all, App. D.3)
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4        # actor and critic
  buffer_size: 1000000
  learning_starts: 10000       # initial environment batch
  batch_size: 256
  train_freq: 3000             # environment batch per iteration ...
  gradient_steps: -1           # ... then as many updates as env steps (1 per step: 3000)
  gamma: 0.99
  tau: 0.005                   # target-network EMA
  n_critics: 2
  n_action_samples: 20         # MPO: actions per state
  kl_epsilon: 0.1              # MPO: non-parametric (E-step) KL
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01        # MPO: beta_mu
  kl_std_epsilon: 1.0e-5       # MPO: beta_Sigma
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's Appendix G levels (cvar_0.5, cvar_0.3, cvar_0.1)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 100

WalkerRun-RWRL:
  # Table 2 (shared by every method; the same 3 x 256 architecture for all, App. D.3)
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4        # actor and critic
  buffer_size: 1000000
  learning_starts: 10000       # initial environment batch
  batch_size: 256
  train_freq: 3000             # environment batch per iteration ...
  gradient_steps: -1           # ... then as many updates as env steps (1 per step: 3000)
  gamma: 0.99
  tau: 0.005                   # target-network EMA
  n_critics: 2
  n_action_samples: 20         # MPO: actions per state
  kl_epsilon: 0.1              # MPO: non-parametric (E-step) KL
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01        # MPO: beta_mu
  kl_std_epsilon: 1.0e-5       # MPO: beta_Sigma
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's Appendix G levels (cvar_0.5, cvar_0.3, cvar_0.1)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 100

QuadrupedWalk-RWRL:
  # Table 2 (shared by every method; the same 3 x 256 architecture for all, App. D.3)
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4        # actor and critic
  buffer_size: 1000000
  learning_starts: 10000       # initial environment batch
  batch_size: 256
  train_freq: 3000             # environment batch per iteration ...
  gradient_steps: -1           # ... then as many updates as env steps (1 per step: 3000)
  gamma: 0.99
  tau: 0.005                   # target-network EMA
  n_critics: 2
  n_action_samples: 20         # MPO: actions per state
  kl_epsilon: 0.1              # MPO: non-parametric (E-step) KL
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01        # MPO: beta_mu
  kl_std_epsilon: 1.0e-5       # MPO: beta_Sigma
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's Appendix G levels (cvar_0.5, cvar_0.3, cvar_0.1)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 100

QuadrupedRun-RWRL:
  # Table 2 (shared by every method; the same 3 x 256 architecture for all, App. D.3)
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4        # actor and critic
  buffer_size: 1000000
  learning_starts: 10000       # initial environment batch
  batch_size: 256
  train_freq: 3000             # environment batch per iteration ...
  gradient_steps: -1           # ... then as many updates as env steps (1 per step: 3000)
  gamma: 0.99
  tau: 0.005                   # target-network EMA
  n_critics: 2
  n_action_samples: 20         # MPO: actions per state
  kl_epsilon: 0.1              # MPO: non-parametric (E-step) KL
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01        # MPO: beta_mu
  kl_std_epsilon: 1.0e-5       # MPO: beta_Sigma
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's Appendix G levels (cvar_0.5, cvar_0.3, cvar_0.1)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 100

SafePointMass-v0:
  # Quick try, not a paper setting (seconds to minutes on a CPU): 2 x 64 nets, short run
  n_timesteps: 10000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  train_freq: 100
  gradient_steps: 50
  gamma: 0.95         # 100-step episodes
  tau: 0.005
  n_critics: 2
  n_action_samples: 20
  kl_epsilon: 0.1
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01
  kl_std_epsilon: 1.0e-5
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[64, 64])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: the env's (SafePointMass: cvar_0.5, expectation)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 10               # per 100-step episode (the RWRL tasks: 100 of 1000)
  cost_horizon: 100            # the episode length the budget is per (the RWRL tasks: 1000)

PointMass-v0:
  # Quick try, not a paper setting (seconds to minutes on a CPU): 2 x 64 nets, short run
  n_timesteps: 10000
  policy: 'MlpPolicy'
  learning_rate: 3.0e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  train_freq: 100
  gradient_steps: 50
  gamma: 0.9          # 100-step episodes; the setting of scripts/learning_check.py
  tau: 0.005
  n_critics: 2
  n_action_samples: 20
  kl_epsilon: 0.1
  action_penalty_epsilon: 1.0e-3
  kl_mean_epsilon: 0.01
  kl_std_epsilon: 1.0e-5
  dual_lr: 0.01
  policy_kwargs: "dict(net_arch=[64, 64])"
  # MPAC's own options (App. D.4, Appendix G)
  use_vector_reward: true
  reward_risks: null           # null: expectation (PointMass has a scalar reward only)
  cost_risk: 'cvar_0.1'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.1
  weighting: 'influence'
  influence_tau: 0.1
  safety: 'crpo'
  cost_limit: 10               # PointMass-v0 has no cost: the constraint is inactive
  cost_horizon: 100
