# Why MPAC walks less than CRPO on the walker walk, screen 3 (docs/results.md, "The second task: the walker
# walk"): MPAC without the robust targets. Seed 78, 100k steps, the shared settings of protocols/cpu_walker.yml.
#
# Measured first (protocols/cpu_walker.yml, seed 78; `scripts/inspect_influence.py --e-step` on its final
# model, at its own 1000 nominal states): the policy step there is the task head's (its mean shift's cosine
# with the task head's own +1.00, with the cost's +0.37); the hinge penalty acts at 0.6% of those states; the
# task head's values differ by 0.018 over 20 sampled actions (upright's 0.095). So at the end the constraint
# does not steer the step, and the task critic's guidance does not improve the walk.
#
# Hypothesis: the robust targets (App. D.1: the worst of the perturbed next states s + (s' - s)(1 + x),
# x ~ U[-eps, eps]^d, CVaR 0.1 for the task head) lower the value of moving states more than of still ones
# (s' = s is not perturbed), so on the walker they favour postures that barely move, as at the cartpole's rest.
# The variant `mpac_nonrobust` = cpu_walker.yml's `mpac` with `robust: false` (the plain TD target at the
# observed next state, the constraint as in the table). Seed 78 (a seed of that table; a configuration chosen
# here is judged on new seeds).
#
#   python scripts/reproduce.py protocols/diag_walker3.yml -o results/cpu_diag_walker3 --n-jobs 1 --methods mpac_nonrobust
#
# The rule, written before the job ran (2026-12-25). "Late" = the mean of its training evaluations at 60k, 80k
# and 100k (3 episodes each); the table's MPAC on seed 78: 62.0, CRPO: 87.5.
# - the robust targets hold MPAC if mpac_nonrobust's late mean >= 1.5 x 62.0 = 93.0 with nominal cost <= 100
#   (torso 0.3, the final or the selected model); then a non-robust walker MPAC is a candidate for new seeds.
# - otherwise the robust targets are not what holds MPAC on the walker, and the results page says what they did.
name: diag_walker3
description: why MPAC walks less than CRPO on the walker walk, screen 3 - cpu_walker.yml's MPAC without the robust targets, seed 78, 100k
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
  mpac_nonrobust:
    algo: mpac
    hyperparams:
      robust: false
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.1, 0.01, 0.01]
      cost_e_step: hinge
      lagrange_multiplier_min: 2.0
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
