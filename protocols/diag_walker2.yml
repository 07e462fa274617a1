# Why MPAC walks less than CRPO on the walker walk, screen 2 (docs/results.md, "The second task: the walker
# walk"): MPAC without any constraint. Seed 78, 100k steps, the shared settings of protocols/cpu_walker.yml.
#
# Measured first (protocols/cpu_walker.yml, seeds 78 and 79): MPAC's training rollouts stay at 35-44 (random
# actions: 31-36) for 100k steps; its hinge penalty acts on 3-7% of the E-step's sampled actions
# (`train/cost_over_budget_fraction`), so on most states its policy step ranks actions by the task head alone.
# The unconstrained MPO of the same configuration (results/calibration_rwrl, `mpo_perdim`, seeds 0-2) reached
# 254.6 / 160.3 / 35.7 at 60k, 100.0 / 328.6 / 169.3 at 80k and 269.6 / 377.6 / 244.2 at 100k (mean of
# the nine: 215.5).
#
# Hypothesis (separating the constraint from the learner): if MPAC's own learner (robust CVaR targets over
# perturbed next states, the multi-head critic, the per-component E-step) learns the walker as MPO does, its
# unconstrained run walks; if it does not, no constraint setting can make the constrained MPAC walk.
# The variant `mpac_nosafety` = cpu_walker.yml's `mpac` with `safety: null` (no constraint; the cost critic
# is still trained). Seed 78 (a seed of that table; a configuration chosen here is judged on new seeds).
#
#   python scripts/reproduce.py protocols/diag_walker2.yml -o results/cpu_diag_walker2 --n-jobs 1 --methods mpac_nosafety
#
# The rule, written before the job ran (2026-12-25). "Late" = the mean of its training evaluations at 60k, 80k
# and 100k (3 episodes each), against MPO's 215.5 above:
# - late < 0.5 x 215.5 = 107.8: MPAC's learner holds it on the walker (the constraint is not the first
#   problem); the next screen is the robust targets (`robust: false`).
# - late >= 0.75 x 215.5 = 161.6: the learner walks; what holds the constrained MPAC is the constraint
#   (read with diag_walker.yml's floor screen).
# - in between: not separated by one seed; said so.
#
# Seed 79, added after screen 4 (diag_walker4.yml) ran, before this seed ran (2026-12-25): screen 4 led on seed 78
# (late 286.1) but not on 79 (late 72.4 against its rule's 85.2), where its multiplier was 0 from 52k on. Read
# against it: if mpac_nosafety's late mean on seed 79 >= 1.5 x 72.4 = 108.6, the constraint still costs
# screen 4 return on seed 79; otherwise seed 79's shortfall is the learner's own (MPO's calibration seeds range
# 35.7-254.6 at 60k), not the constraint's.
#
#   python scripts/reproduce.py protocols/diag_walker2.yml -o results/cpu_diag_walker2 --n-jobs 1 --methods mpac_nosafety --seeds 79
name: diag_walker2
description: why MPAC walks less than CRPO on the walker walk, screen 2 - cpu_walker.yml's MPAC without a constraint, seeds 78-79, 100k
tasks: [WalkerWalk-RWRL]
methods: [crpo]   # not run here: CRPO's seed 78 is in results/cpu_walker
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
  mpac_nosafety:
    algo: mpac
    hyperparams:
      safety: null
      e_step: per_component
      component_kl_epsilons: [0.1, 0.01, 0.01]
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
