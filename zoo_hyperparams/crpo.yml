# CRPO (Xu et al. 2021) on MPO: scalar reward, no robustness, CRPO switch on the cost critic.
#
# RL Zoo hyperparameter file (scripts/train.py --algo crpo reads it); one entry per RWRL id, then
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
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
  # CRPO's own options
  use_vector_reward: false
  reward_risks: 'expectation'
  robust: false
  safety: 'crpo'
  cost_limit: 10               # PointMass-v0 has no cost: the constraint is inactive
  cost_horizon: 100
