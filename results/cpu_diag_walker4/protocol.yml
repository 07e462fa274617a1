# Why MPAC walks less than CRPO on the walker walk, screen 4 (docs/results.md, "The second task: the walker
# walk"): the constraint's level from the training episodes' cost. Seeds 78 and 79, 100k steps, the shared settings of
# protocols/cpu_walker.yml.
#
# Measured first:
# - screen 1 (diag_walker.yml, no floor): fails its rule (late 46.6, nominal 56.4 at cost 2); the multiplier
#   was 0 to 40k and 0.02-0.84 after, the estimate at the budget (9.1-11.2) from 40k, while the training
#   episodes cost 33-58 and the evaluations 0.7-14.
# - screen 2 (diag_walker2.yml, no constraint): the same seed walks (283.7 at 60k, 265.6 at 80k).
# - `scripts/cost_estimate_check.py` on the table's final models (2 episodes each, mean actions): MPAC's
#   estimate Q_c(s, pi(s)) at its own states 7.47 and 4.88 against a discounted cost that followed of 1.61 and
#   0.05 (seeds 78, 79); CRPO's (expectation, non-robust) 9.87 against 1.08 (seed 78). Every cost critic here
#   puts the policy's cost at 3-100x what follows, near the budget, while its episodes cost 5-20 of 100.
#
# Hypothesis: the constraint's level is read from a cost critic that overestimates the cost of the walker's
# policies several-fold, so the constrained methods stop at a fraction of the budget; any multiplier above 0
# then turns the task head's small differences between actions (0.018 over 20 sampled actions at the table
# MPAC's states) into a step towards lower cost. Measuring the level on what the budget bounds (the mean
# cost of the last 10 training episodes, Stooke et al. 2020's PID Lagrangian input) and using the critic only
# for the direction (`cost_e_step: penalty`, Q_i - lambda Q_c: a constant bias does not change the ranking)
# lets MPAC spend its budget. The variant `mpac_episodes` = cpu_walker.yml's `mpac` with
# `constraint_states: episodes`, `cost_e_step: penalty`, `lagrange_multiplier_min: 0`,
# `lagrangian_pid_clip: 10` (cartpole screen 16's anti-windup; docs/rest_trap.md). Seeds 78 and 79 (the
# two seeds of that table that have run; a configuration chosen here is judged on new seeds).
#
#   python scripts/reproduce.py protocols/diag_walker4.yml -o results/cpu_diag_walker4 --n-jobs 2 --methods mpac_episodes
#
# The rule, written before the job ran (2026-12-25). "Late" = the mean of its training evaluations at 60k, 80k
# and 100k (3 episodes each); the table's MPAC: 62.0 (seed 78) and 56.8 (seed 79), CRPO: 87.5 and 93.5.
# - a lead on a seed if mpac_episodes's late mean >= 1.5 x the table MPAC's (93.0, 85.2) with nominal cost <= 100
#   (torso 0.3, the final or the selected model); a lead on both seeds makes it a candidate, judged beside CRPO
#   on new seeds.
# - otherwise the critic's level is not what holds MPAC on the walker, and the results page says what it did.
# Read either way: the grid's share of episodes within budget (the cartpole's screen 15 lost it off nominal).
name: diag_walker4
description: why MPAC walks less than CRPO on the walker walk, screen 4 - cpu_walker.yml's MPAC with the constraint on the training episodes' cost and the penalty E-step, seeds 78-79, 100k
tasks: [WalkerWalk-RWRL]
methods: [crpo]   # not run here: CRPO's seeds 78-79 are in results/cpu_walker
seeds: [78, 79]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 3.0e-4
  kl_per_dim_total: false

variants:
  mpac_episodes:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: episodes
      e_step: per_component
      component_kl_epsilons: [0.1, 0.01, 0.01]
      cost_e_step: penalty
      lagrange_multiplier_min: 0.0
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      lagrangian_pid_clip: 10.0
      weighting: fixed
      fixed_weights: [1.0, 0.0, 0.0]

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
  best_feasible: true

report:
  reference: crpo
  reps: 2000
  seed: 0
