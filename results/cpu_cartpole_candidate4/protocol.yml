# The fourth rest-trap candidate of docs/rest_trap.md at the CPU table's full length: the third candidate
# (protocols/cpu_cartpole_candidate3.yml: per-component E-steps, the per-component penalty E-step, the PID
# Lagrangian on recent states) with the policy step on the task component alone (fixed weights [0, 0, 1]),
# screen 12's `task_only` (protocols/diag_rest12.yml). On seed 45 the third candidate returned 93.1 at the
# nominal pole length and CRPO 319.7; screen 12 asked which block of the difference costs the return, and
# its rungs, written down before they ran, separate the constraint (CRPO with the PID Lagrangian) from the
# reward side (the third candidate without the mixture of the components).
#
# What this configuration is: MPAC's critics (one per component, the paper's risk measures over 5 perturbed
# next states; the cost critic with cvar_0.1) and MPO, with the influence weights replaced by all weight on
# the env's own reward (the `task` component). The other components' critics are still trained (and logged)
# but do not enter the policy step: it is the measured answer to "which perspective should lead", not the
# paper's state-dependent weighting.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate4.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate4.yml -o results/cpu_cartpole_candidate4 --n-jobs 2
#
# Run only if screen 12's task_only passes its own rule (final nominal return >= 250 at cost <= 100 on seed
# 45); that result was not known when this file was written.
#
# Seeds 49-51: none of 0-24, 30-34, 40-48 (every seed used so far). The scalar CRPO runs beside it.
#
# The rule, written before any of these jobs ran (the second and third candidates'): the candidate becomes
# MPAC's recommended configuration (the label `mpac` of the next CPU table; the paper's keeps `mpac_paper`)
# if, at the nominal pole length on seeds 49-51 (the decision waits for all three), (a) its mean return is
# at least 1.3 x CRPO's on the same seeds, (b) its episode cost is <= 100 on at least 2 of the 3 seeds and
# (c) no seed returns below 50 (at rest). Otherwise MPAC's defaults stay the paper's, and the results page
# says what it did. (Any seed that fails (c) decides it early.) "Nominal return" is the final grid's mean
# return at the nominal pole length (1.0), as in the CPU tables' report; the grid mean is reported beside
# it, since a policy near its tipping point returns 4 at one set of start states and 240 at another
# (screen 12's scalar_pid on seed 45).
name: cpu_cartpole_candidate4
description: MPAC with the policy step on the task component (fixed weights [0, 0, 1]), the per-component penalty E-step and the PID Lagrangian on recent states vs CRPO, 100k steps, seeds 49-51
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [49, 50, 51]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_task:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [1.0, 1.0e-4, 0.0]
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
