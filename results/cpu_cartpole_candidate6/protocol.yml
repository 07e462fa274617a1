# The sixth rest-trap candidate of docs/rest_trap.md at the CPU table's full length: the recommended MPAC
# (the fifth candidate, RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], unchanged) and the scalar CRPO, each
# also evaluated as the final policy chosen by its constrained evaluations (`evaluation.best_feasible`:
# the training evaluation, 3 nominal episodes every 10k steps, with the highest mean return among those
# with mean cost <= 100; while none is, the cheapest), beside its final policy.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate6.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate6.yml -o results/cpu_cartpole_candidate6 --n-jobs 2
#
# History of this file: its first version (2026-12-24, before any of its jobs ran) held screen 15's
# variant (`constraint_states: episodes`, a proportional multiplier), to run only if screen 15 passed; it
# failed (docs/rest_trap.md, screens 15-16), and no job of that version ran. This version replaces it,
# also before any job ran (2026-12-24).
#
# Why (docs/rest_trap.md, "Screen 16" and "A final policy chosen by its constrained evaluations"): the
# recommended MPAC's PID multiplier cycles, the policy swinging while it is near 0 and resting at its
# peaks, and the final policy is whichever phase the 100k-th step falls in (v2 seed 57: 0 at cost 0 with
# 364 / 64 at 90k). The Zoo's best_model.zip of two runs at rest at the end was also their best
# evaluation within the budget; evaluated on the grid (episodes and perturbations the selection never
# saw): v2 seed 57's 314.3 nominal at cost 57 (grid 322.0, 100% of the episodes within budget; its final
# model 0.0), screen 16 seed 60's 636.5 at cost 21 (grid 622.3, 95.2%; final 1.2).
#
# Seeds 62-64: none of 0-24, 30-34, 40-61 (every seed used so far, the v2 table's 55-59 included).
#
# The rule, written before any of these jobs ran (2026-12-24). "Nominal" is the grid's mean return at the
# nominal pole length (1.0) and "cost" its mean episode cost, as in the CPU tables' report. Compared: the
# `_selected` rows of MPAC and CRPO (the same selection for both). The candidate passes if, on seeds
# 62-64 (the decision waits for all three), (a) mpac_selected's mean nominal return is at least 1.3 x
# crpo_selected's, (b) its nominal cost is <= 100 on at least 2 of the 3 seeds, (c) no seed's nominal
# return is below 50 (at rest), and (d) its share of grid episodes within the budget is at least
# crpo_selected's minus 2 points. Then the v3 table (all methods, `evaluation.best_feasible: true`, 5 new
# seeds) is run with the selection, and its headline is the `_selected` rows with the final rows beside
# them. Otherwise the results page says what the selection did, and the v3 table reports the final rows.
# Read either way: the final rows (the paper's protocol), the steps selected, and CRPO's final vs selected.
name: cpu_cartpole_candidate6
description: the recommended MPAC and CRPO, each as its final policy and as the best evaluation within the budget, 100k steps, seeds 62-64
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [62, 63, 64]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

# `mpac` repeats RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], as protocols/cpu_cartpole_v2.yml does
variants:
  mpac:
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
  best_feasible: true

report:
  reference: crpo
  reps: 2000
  seed: 0
