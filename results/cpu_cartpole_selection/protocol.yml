# How the shared configuration of protocols/cpu_cartpole.yml is chosen: MPO alone, on seeds 0-5 (not
# the table's seeds 10-14), with the table's shared settings and one MPO hyperparameter changed at a
# time. Every variant does the same number of updates on the same networks, so every method of the
# table keeps its job time (MPAC, the slowest, takes 24-29 minutes per job at these settings).
#
#   python scripts/reproduce.py protocols/cpu_cartpole_selection.yml -o results/cpu_cartpole_selection
#
# The variants (the table's settings otherwise; its MPO hyperparameters are the paper's Table 2):
#   mpo               the paper's hyperparameters
#   mpo_lr_1e3        actor and critic learning rate 1e-3 instead of 3e-4
#   mpo_std_1e4       covariance KL bound beta_Sigma 1e-4 instead of 1e-5: the policy's std may shrink
#                     faster (at 1e-5 it stays near its initial 0.3 over the 47.5k updates, and the
#                     bound's dual keeps growing: the M-step would move the std further)
#   mpo_eps_02        E-step KL bound epsilon 0.2 instead of 0.1
#   mpo_std_1e3       beta_Sigma 1e-3
# mpo_std_1e4, mpo_eps_02 and mpo_std_1e3 ran on seeds 0 and 1 only: each was below mpo on seed 1 by
# more than the spread of mpo's two seeds (nominal returns 481, 500 and 438 against mpo's 789; mpo's
# seed 0: 713). On seeds 0-2, mpo and mpo_lr_1e3 tie at the nominal pole length (means 769 and 778),
# so both run on seeds 3-5 as well. The rule, written before those runs: the table switches to
# learning_rate 1e-3 if mpo_lr_1e3's mean nominal return over seeds 0-5 is above mpo's and it has no
# more seeds below 700 than mpo; otherwise the table keeps the paper's 3e-4.
name: cpu_cartpole_selection
description: MPO on CartpoleSwingup-RWRL, seeds 0-5, the CPU table's settings and one-at-a-time changes
tasks: [CartpoleSwingup-RWRL]
methods: [mpo]
seeds: [0, 1, 2, 3, 4, 5]   # mpo and mpo_lr_1e3; the other variants name their own
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500

variants:
  mpo_lr_1e3:
    algo: mpo
    hyperparams: {learning_rate: 1.0e-3}
  mpo_std_1e4:
    algo: mpo
    hyperparams: {kl_std_epsilon: 1.0e-4}
    seeds: [0, 1]
  mpo_eps_02:
    algo: mpo
    hyperparams: {kl_epsilon: 0.2}
    seeds: [0, 1]
  mpo_std_1e3:
    algo: mpo
    hyperparams: {kl_std_epsilon: 1.0e-3}
    seeds: [0, 1]

training:
  eval_freq: 10000
  eval_episodes: 3
  save_freq: -1
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: mpo
  reps: 2000
  seed: 0
