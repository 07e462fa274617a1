# Why MPAC rests on the cartpole swing-up, screen 20 (docs/rest_trap.md, "Screen 20"): the recommended MPAC
# with the hinge penalty, seed 66, 100k steps, also evaluated as its best evaluation within the budget.
#
# Measured first (`scripts/inspect_influence.py --lambda-response`, no training): the v3 table's `mpac` seed 66
# ended at the rest (1.0 / 0 nominal) with lambda 3.67. At its rest states the task critic's values hardly
# differ between the sampled actions (spread 0.005; the cost critic's 0.056), so with
# `cost_e_step: penalty` a lambda of 0.1 already points the policy step along the cost's own (cosine 0.73;
# 0.94 at lambda 1): any multiplier above ~0.1 holds the policy at the rest, although there Q_c(s, pi(s)) is
# 1.8, far under the discounted budget of 10. Its swinging 90k model (223 / 0 nominal) is valued at 16.3, 58%
# of its sampled actions over the budget.
#
# Hypothesis: the penalty acting at states that are within the budget holds the rest. `cost_e_step: hinge`
# ranks by Q_task - lambda max(0, Q_c - 10): actions whose cost value is within the budget are not pushed,
# whatever lambda (the state-wise constraint Q_c(s, a) <= B, Feasible Actor-Critic, Ma et al. 2021). The
# variant: `mpac_hinge` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] with `cost_e_step: hinge`. Seed 66: the
# v3 seed whose recommended MPAC is at the rest at 100k (a diagnostic use of it; the v3 `mpac` row is
# unchanged, and a candidate from this screen is judged on new seeds 70+).
#
#   python scripts/reproduce.py protocols/diag_rest20.yml -o results/cpu_diag_rest20 --n-jobs 1 --methods mpac_hinge
#
# The rule, written before the job ran (2026-12-24; "nominal" = the final grid's mean return at pole length
# 1.0, on the final model and on the selected one):
# - lead (worth seed 62, the candidate-6 seed unsafe off the nominal pole, then new seeds beside CRPO):
#   nominal return >= 250 at nominal cost <= 100 on the final and on the selected model, >= 90% of the
#   grid's episodes within budget on both, and no training evaluation below 50 from 50k on.
# - read either way: against the recommended MPAC's seed 66 (final 1.0 / 0, 100% of the grid within budget;
#   selected 223.4 / 0, 98.4%), the multiplier's trajectory and train/cost_over_budget_fraction.
# - no lead: the penalty at within-budget states is not what holds the rest at this scale.
# Seed 62 (added 2026-12-24 at 12:55, while seed 66's job was at 40k steps and before any job of seed 62):
# run if seed 66 is a lead, under the same rule, read against the recommended MPAC's seed 62 (candidate 6:
# final 726.8 / 26 nominal, 34.9% of the grid within budget; selected 733.6, 50.8%): seed 66 is the rest,
# seed 62 the swing unsafe off the nominal pole. Both leads make protocols/cpu_cartpole_candidate7.yml next.
#
#   python scripts/reproduce.py protocols/diag_rest20.yml -o results/cpu_diag_rest20 --n-jobs 1 --methods mpac_hinge --seeds 62
name: diag_rest20
description: why MPAC rests on the cartpole swing-up, screen 20 - the recommended MPAC with cost_e_step hinge, seed 66, 100k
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
  mpac_hinge:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: hinge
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
