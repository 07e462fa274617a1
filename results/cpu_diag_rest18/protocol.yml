# Why MPAC is not safe off the nominal pole, screen 18 (docs/rest_trap.md, "Screen 17" and before it
# "A final policy chosen by its constrained evaluations"): the recommended MPAC with a wider uncertainty
# set, seed 62, 100k steps, also evaluated as its best evaluation within the budget.
#
# Measured first (protocols/cpu_cartpole_candidate6.yml, seed 62): the recommended MPAC earned 726.8 at the
# nominal pole length at cost 26, but at pole lengths 0.75-0.925 its episodes cost 175-530 (and 114-204 at
# 1.025, 1.075, 1.175), so 34.9% of the grid's episodes kept the budget (the selected model 50.8%); CRPO's
# policies cost 0 at every pole length on seeds 62-64. The swing runs the cart to the edge of its zone, and
# a pole that swings faster or slower pushes it over.
#
# Hypothesis: the uncertainty set P_s,a (App. D.1: each coordinate of the state change s' - s scaled by a
# factor in [1 - eps, 1 + eps], eps = 0.1) is too narrow for the grid. The pole's angular acceleration
# scales as g / L, so over the grid's pole lengths [0.75, 1.25] it changes by up to 1 / 0.75 - 1 = 33%;
# eps = 0.1 covers L in about [0.91, 1.11], which is where seed 62's episodes kept the budget. The variant:
# `mpac_eps033` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] with `perturbation_epsilon: 0.33` (every
# head's set: the package has no per-head eps; RAMU's reference uses 0.2). Seed 62: the seed of the
# measurement (a diagnostic seed, as in screen 17).
#
#   python scripts/reproduce.py protocols/diag_rest18.yml -o results/cpu_diag_rest18 --n-jobs 1 --methods mpac_eps033
#
# The rule, written before the job ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0, on the final model and on the selected one):
# - lead (worth seeds 60-61 and then new seeds beside CRPO): the share of the grid's episodes within
#   budget >= 90% on the final and on the selected model, nominal return >= 350 (1.3 x CRPO's 274 on
#   seed 62) on both, nominal cost <= 100.
# - read either way: grid safety and nominal return against eps 0.1's (34.9% / 726.8 final, 50.8% / 733.6
#   selected) and against screen 17's margin, and the per-pole-length costs (does the safe range widen?).
# - no lead: a wider set alone is not the lever at this scale.
name: diag_rest18
description: why MPAC is not safe off the nominal pole, screen 18 - the recommended MPAC with perturbation_epsilon 0.33, seed 62, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # not run here: the screen is the variant alone (CRPO's seed 62: cpu_cartpole_candidate6)
seeds: [62]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_eps033:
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
      perturbation_epsilon: 0.33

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
