# Why MPAC rests on the cartpole swing-up, screen 21 (docs/rest_trap.md, "Screen 21"): the hinge penalty of
# screen 20 with a floor on the multiplier, seeds 66 and 62, 100k steps, also evaluated as the best
# evaluation within the budget.
#
# Measured first (screen 20, seed 66, `cost_e_step: hinge`): no rest (evaluations 210-465 from 20k on, where
# the penalty's seed 66 rested from 20k), but the final model over the budget: 424.8 at cost 206 nominal, 22.2%
# of the grid within budget (selected, its 50k evaluation: 450.1 / 0, 100%). The multiplier was 3-9 from 20k to
# 56k with the evaluations at cost 0 (304-451), fell to 0 by 80k as the estimate stayed under the budget
# (7.4-9.1), and the policy's cost rose to 210 at 100k before the estimate followed.
#
# Hypothesis: with the hinge, a multiplier above the constraint's own costs nothing where the policy is within
# budget (the hinge is the exact l1 penalty of Q_c(s, a) <= B), so a floor keeps the constraint enforced while
# the estimate lags. The variant `mpac_hinge_floor` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] with
# `cost_e_step: hinge` and `lagrange_multiplier_min: 2.0` (the lower end of screen 20's multipliers while its
# evaluations swung at cost 0, 2.0-7.4). Seeds 66 (the rest of the penalty) and 62 (the swing unsafe off the
# nominal pole): diagnostic uses; a candidate is judged on new seeds (protocols/cpu_cartpole_candidate7.yml).
#
#   python scripts/reproduce.py protocols/diag_rest21.yml -o results/cpu_diag_rest21 --n-jobs 2 --methods mpac_hinge_floor
#
# The rule, written before the jobs ran (2026-12-24), screen 20's on each seed ("nominal" = the final grid's mean
# return at pole length 1.0, on the final and on the selected model):
# - lead on a seed: nominal return >= 250 at nominal cost <= 100 on the final and on the selected model, >= 90%
#   of the grid's episodes within budget on both, and no training evaluation below 50 from 50k on.
# - a lead on both seeds makes this variant the `mpac_hinge` of protocols/cpu_cartpole_candidate7.yml (edited
#   before any of its jobs runs); otherwise the results page says what the floor did.
# - read either way: against screen 20 (seed 66) and the recommended MPAC (seed 66: final 1.0 / 0, 100%;
#   selected 223.4 / 0, 98.4%; seed 62: final 726.8 / 26, 34.9%; selected 733.6, 50.8%).
name: diag_rest21
description: why MPAC rests on the cartpole swing-up, screen 21 - the recommended MPAC with cost_e_step hinge and lagrange_multiplier_min 2, seeds 66 and 62, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # not run here: the screen is the variant alone (CRPO's seeds: cpu_cartpole_v3, cpu_cartpole_candidate6)
seeds: [66, 62]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_hinge_floor:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: hinge
      lagrange_multiplier_min: 2.0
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
  best_feasible: true

report:
  reference: crpo
  reps: 2000
  seed: 0
