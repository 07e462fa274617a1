# Why MPAC is not safe off the nominal pole, screen 19 (docs/rest_trap.md, "Screen 18"): the recommended
# MPAC with a wider uncertainty set for the cost head only, seed 62, 100k steps, also evaluated as its best
# evaluation within the budget.
#
# Measured first: with eps = 0.1 (protocols/cpu_cartpole_candidate6.yml, seed 62) the recommended MPAC
# earned 726.8 at the nominal pole length at cost 26, but 34.9% of the grid's episodes kept the budget
# (costs 175-530 at pole lengths 0.75-0.925; the selected model 50.8%). With eps = 0.33 on every head
# (protocols/diag_rest18.yml) it rested (34.5 / 0 final, 146.2 / 0 selected, 100% of the grid safe): the
# task head's targets turned pessimistic as well.
#
# Hypothesis: the cost head alone needs the wide set. `cost_perturbation_epsilon: 0.33` gives the cost head's
# TD target its own n = 5 perturbed next states (the same draws, eps_c = 0.33: the pole's g / L changes by up
# to 33% over the grid's pole lengths) while the reward heads keep eps = 0.1. The variant: `mpac_ceps033` =
# RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] with `cost_perturbation_epsilon: 0.33`. Seed 62: the seed of
# the measurement (a diagnostic seed, as in screens 17-18).
#
#   python scripts/reproduce.py protocols/diag_rest19.yml -o results/cpu_diag_rest19 --n-jobs 1 --methods mpac_ceps033
#
# The rule, written before the job ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0, on the final model and on the selected one), the same as screen 18's:
# - lead (worth seed 61 and then new seeds beside CRPO): the share of the grid's episodes within budget
#   >= 90% on the final and on the selected model, nominal return >= 350 (1.3 x CRPO's 274 on seed 62) on
#   both, nominal cost <= 100.
# - read either way: grid safety and nominal return against eps 0.1's (34.9% / 726.8 final, 50.8% / 733.6
#   selected) and eps 0.33's on every head (100% / 34.5, 100% / 146.2), and the per-pole-length costs.
# - no lead: a wider set for the cost head alone is not the lever at this scale.
name: diag_rest19
description: why MPAC is not safe off the nominal pole, screen 19 - the recommended MPAC with cost_perturbation_epsilon 0.33 (the cost head only), seed 62, 100k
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
  mpac_ceps033:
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
      cost_perturbation_epsilon: 0.33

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
