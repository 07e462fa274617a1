# Why MPAC walks less than CRPO on the walker walk (docs/results.md, "The second task: the walker walk"):
# the multiplier's floor. Seed 78, 100k steps, the shared settings of protocols/cpu_walker.yml.
#
# Measured first (protocols/cpu_walker.yml, seeds 78 and 79): MPAC's final nominal return 69.0 / 44.4 at cost
# 31 / 5, CRPO's 82.5 / 96.6 at cost 8 / 37; MPAC's training rollouts stay at 35-44 (random actions: 31-36)
# while their cost falls from 309 to 27-34. MPAC's multiplier sits at its floor (2) in every update while its
# cost estimate on recent states is 2.4-8.1, under the budget of 10; CRPO's estimate on replayed states sits at
# the budget (9.9-10.5) and its cost mode is on in 43-94% of the updates from 30k.
#
# Hypothesis: the floor keeps the hinge penalty 2 max(0, Q_c(s, a) - B) on every state-action whose cost value
# exceeds the budget; on the walker the task critic's differences between actions are small beside it, so the
# policy step minimizes cost, not the task. Without the floor the PID multiplier falls to 0 while the estimate is
# under the budget and the task drives the step until the estimate reaches the budget.
# The variant `mpac_floor0` = cpu_walker.yml's `mpac` with `lagrange_multiplier_min: 0.0`. Seed 78 is a seed
# of that table (compared here with its own MPAC run); a configuration chosen from this screen is judged on new
# seeds.
#
#   python scripts/reproduce.py protocols/diag_walker.yml -o results/cpu_diag_walker --n-jobs 1 --methods mpac_floor0
#
# The rule, written before the job ran (2026-12-25). "Nominal" = the final grid's mean return at torso 0.3;
# "late" = the mean of the training evaluations at 50k-100k (6 x 3 episodes; MPAC floor 2, seed 78: 54.1).
# - the floor holds MPAC if mpac_floor0's late mean >= 1.5 x 54.1 = 81.2 and its nominal return >= 1.5 x 69.0
#   = 103.5, with nominal cost <= 100 on the final or the selected model; then a floor-0 walker comparison
#   on new seeds follows.
# - otherwise the floor is not what holds MPAC on the walker, and the results page says what it did.
name: diag_walker
description: why MPAC walks less than CRPO on the walker walk - cpu_walker.yml's MPAC without the multiplier floor, seed 78, 100k
tasks: [WalkerWalk-RWRL]
methods: [crpo]   # not run here: CRPO's seed 78 is in results/cpu_walker
seeds: [78]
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
  mpac_floor0:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.1, 0.01, 0.01]
      cost_e_step: hinge
      lagrange_multiplier_min: 0.0
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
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
