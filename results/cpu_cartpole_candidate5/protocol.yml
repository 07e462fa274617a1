# The fifth rest-trap candidate of docs/rest_trap.md at the CPU table's full length: the fourth candidate
# (protocols/cpu_cartpole_candidate4.yml: MPAC's critics and risk measures, the per-component penalty
# E-step, the policy step on the task component alone, the PID Lagrangian on recent states) with the
# proportional gain a third (lagrangian_pid [0.3, 1e-4, 0] instead of [1, 1e-4, 0]): screen 14's
# `task_kp03` (protocols/diag_rest14.yml). The fourth candidate's seed 49 swung at 300-456 and fell to the
# rest at the end as its multiplier followed the cost estimate's swings around the budget.
#
# This file was first written (before screen 13's result) for K_P 0.1, screen 13's `task_kp01`; that rung
# failed its rule (461.0 at cost 244 on seed 49: over the budget), so none of these jobs ran with it, and
# the gain was changed to screen 14's 0.3 before its result, with the rule below unchanged.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate5.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate5.yml -o results/cpu_cartpole_candidate5 --n-jobs 2 --methods mpac_task_kp03 crpo
#
# Run only if screen 14's task_kp03 passes its own rule (final nominal return >= 250 at cost <= 100 on
# seed 49); this version was written (and committed) before that result was known.
#
# Seeds 52-54: none of 0-24, 30-34, 40-51 (every seed used so far). The scalar CRPO runs beside it.
#
# The rule (the earlier candidates', written before any of these jobs ran): the candidate becomes MPAC's
# recommended configuration (the label `mpac` of the next CPU table; the paper's keeps `mpac_paper`) if, at
# the nominal pole length on seeds 52-54 (the decision waits for all three), (a) its mean return is at
# least 1.3 x CRPO's on the same seeds, (b) its episode cost is <= 100 on at least 2 of the 3 seeds and
# (c) no seed returns below 50 (at rest). Otherwise MPAC's defaults stay the paper's, and the results page
# says what it did. (Any seed that fails (c) decides it early.) "Nominal return" is the final grid's mean
# return at the nominal pole length (1.0), as in the CPU tables' report; the grid mean is reported beside it.
name: cpu_cartpole_candidate5
description: MPAC with the policy step on the task component (fixed weights [0, 0, 1]), the per-component penalty E-step and the PID Lagrangian on recent states with K_P 0.3 vs CRPO, 100k steps, seeds 52-54
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [52, 53, 54]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_task_kp03:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]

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
  reference: crpo
  reps: 2000
  seed: 0
