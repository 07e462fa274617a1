# Why MPAC is not safe off the nominal pole, screen 17 (docs/rest_trap.md, "A final policy chosen by its
# constrained evaluations"): the recommended MPAC with a training budget below the evaluation's, on seeds
# 61-62, 100k steps, each job also evaluated as its best evaluation within the (evaluation's) budget.
#
# Measured first (protocols/cpu_cartpole_candidate6.yml, seed 62): the recommended MPAC earned 726.8 at the
# nominal pole length at cost 26, but at pole lengths 0.75-0.925 its episodes cost 175-530, so 34.9% of the
# grid's episodes kept the budget (the selected model 50.8%), against CRPO's 100% on the same seed. Its
# swing is tuned to the nominal model, and the constraint sees the nominal model only.
#
# Hypothesis: a margin on the training budget (the constraint held at B_train = 50 per episode, the
# evaluation's budget staying 100) buys the perturbed models the headroom their extra cost needs, at a
# price in nominal return. The variant: `mpac_margin50` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"]
# with `cost_limit: 50`. Seed 62 is the seed of the measurement (a diagnostic seed from now on); seed 61
# has no finished run of any configuration (its screen-16 run was stopped at the start).
#
#   python scripts/reproduce.py protocols/diag_rest17.yml -o results/cpu_diag_rest17 --n-jobs 2 --methods mpac_margin50
#
# The rule, written before the jobs ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0, on the final model and on the selected one):
# - pass: on both seeds, the share of the grid's episodes within budget >= 90%, nominal return >= 350 (1.3 x
#   CRPO's 274 on seed 62), nominal cost <= 100, and no final or selected nominal return below 50. Then the
#   margin joins the recommended configuration as the seventh candidate, run on 3 new seeds beside CRPO
#   (the fifth candidate's rule plus: grid safety >= CRPO's minus 2 points) before the v3 table.
# - read either way: seed 62's grid safety and nominal return against the recommended configuration's
#   (34.9% / 726.8 final, 50.8% / 733.6 selected), the multiplier's share of tables above 1.
# - fail: the margin is not the lever on its own; wider perturbations for the cost head (the
#   uncertainty set the robust cost critic sees) are the next screen.
name: diag_rest17
description: why MPAC is not safe off the nominal pole, screen 17 - the recommended MPAC trained to half the budget, seeds 61-62, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # not run here: the screen is the variant alone (CRPO's seed 62: cpu_cartpole_candidate6)
seeds: [61, 62]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_margin50:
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
      cost_limit: 50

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
