# Why MPAC rests, screen 14 (docs/rest_trap.md): the PID Lagrangian's proportional gain between screen
# 13's two ends, on seed 49.
#
# Screen 13 (protocols/diag_rest13.yml, results/cpu_diag_rest13/), seed 49, the fourth candidate with one
# change each: without a constraint it does not fall (782.1 at the nominal pole length, cost 547: the
# constraint makes the fourth candidate's fall, 3.4 with K_P = 1); with K_P = 0.1 it stays out of the rest
# but over the budget (461.0, cost 244; its multiplier at most 2.8 and 0.4-1.3 from 70k on, the cost
# estimate at 8-12.5 against the discounted budget of 10 while the policy's own cost rose at the end).
# One rung between the two ends:
#
# - `task_kp03`: `lagrangian_pid=[0.3, 1e-4, 0]`, otherwise the fourth candidate.
#
#   python scripts/reproduce.py protocols/diag_rest14.yml -o results/cpu_diag_rest14 --n-jobs 1 --methods task_kp03
#
# The rule, written before the job ran ("nominal" = the final grid's mean return at pole length 1.0):
# `task_kp03` >= 250 nominal at cost <= 100: K_P 0.3 becomes the fifth candidate
# (protocols/cpu_cartpole_candidate5.yml, new seeds 52-54 beside CRPO, its own rule); < 50 (at rest) or
# cost > 100: no proportional gain between 0.1 and 1 is both in budget and out of the rest on this seed,
# and the PID Lagrangian's gain is not the lever (one seed; the results page says so).
name: diag_rest14
description: why MPAC rests, screen 14 - the fourth candidate with K_P 0.3 (between screen 13 ends), seed 49, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # not run here: CRPO's seed 49 is the fourth candidate protocol's (results/cpu_cartpole_candidate4)
seeds: [49]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  task_kp03:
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
