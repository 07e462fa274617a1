# RAMU (Queeney & Benosman 2023): scalar reward, Wang_0.75 risk over perturbed next states for
# reward and cost, CRPO.
#
# RL Zoo hyperparameter file (scripts/train.py --algo ramu reads it); one entry per RWRL id.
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
  # RAMU's own options (Queeney & Benosman 2023; github.com/jqueeney/robust-safe-rl)
  use_vector_reward: false
  reward_risks: 'wang_0.75'
  cost_risk: 'wang_0.75'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.2     # the reference draws 2 * 0.1 * (2u - 1): U[-0.2, 0.2]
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
  # RAMU's own options (Queeney & Benosman 2023; github.com/jqueeney/robust-safe-rl)
  use_vector_reward: false
  reward_risks: 'wang_0.75'
  cost_risk: 'wang_0.75'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.2     # the reference draws 2 * 0.1 * (2u - 1): U[-0.2, 0.2]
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
  # RAMU's own options (Queeney & Benosman 2023; github.com/jqueeney/robust-safe-rl)
  use_vector_reward: false
  reward_risks: 'wang_0.75'
  cost_risk: 'wang_0.75'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.2     # the reference draws 2 * 0.1 * (2u - 1): U[-0.2, 0.2]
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
  # RAMU's own options (Queeney & Benosman 2023; github.com/jqueeney/robust-safe-rl)
  use_vector_reward: false
  reward_risks: 'wang_0.75'
  cost_risk: 'wang_0.75'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.2     # the reference draws 2 * 0.1 * (2u - 1): U[-0.2, 0.2]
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
  # RAMU's own options (Queeney & Benosman 2023; github.com/jqueeney/robust-safe-rl)
  use_vector_reward: false
  reward_risks: 'wang_0.75'
  cost_risk: 'wang_0.75'
  robust: true
  n_perturbations: 5
  perturbation_epsilon: 0.2     # the reference draws 2 * 0.1 * (2u - 1): U[-0.2, 0.2]
  safety: 'crpo'
  cost_limit: 100
