# The CPU-scale Table 1 on the cartpole swing-up, fourth version: protocols/cpu_cartpole_v3.yml's methods,
# ablations and evaluation (each job's final policy, and its best training evaluation within the budget as
# `<label>_selected`) with `mpac` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] after candidate 7: the v3
# `mpac` with `cost_e_step: hinge` and `lagrange_multiplier_min: 2.0` (docs/rest_trap.md, "The policy step's
# answer to the multiplier"). The three ablations change one thing each of that `mpac`. The v3 table stays
# as it ran (paused at MPAC's four seeds, two of them at the rest).
#
# Written 2026-12-24, while protocols/cpu_cartpole_candidate7.yml ran and before its result: this table runs
# only if candidate 7 passes its own rule (then the recommendation changes to its variant); otherwise this
# file is not run and the results page says why.
# Candidate 7 passed its rule (2026-12-24; docs/rest_trap.md, "Candidate 7"), so this table runs. Its first
# job (crpo, seed 73) was started while candidate 7's last MPAC job was still running: CRPO's jobs do not
# depend on the decision, and no MPAC job of this file started before it.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_v4.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_v4.yml -o results/cpu_cartpole_v4 --n-jobs 2
#
# Seeds 73-77: none of the seeds used so far (0-24, 30-34, 40-72), so none used while choosing.
#
# What this table is to show (the targets, written before any of its jobs ran and before candidate 7's
# result, 2026-12-24). The rows they compare: the final rows (the paper's protocol, and candidate 7's rule);
# the `_selected` rows are reported beside them.
#   1. at the nominal pole length, MPAC's mean return over seeds 73-77 >= 1.3 x CRPO's, MPAC's cost <= 100
#      on >= 4 of the 5 seeds, and no MPAC seed below 50 (at rest);
#   2. over the grid (Table 1's IQM, normalized to MPO): MPAC's safety rate >= CRPO's, and its normalized
#      reward >= 1.3 x CRPO's;
#   3. the ablations (3 seeds each, 73-75) say which part of the recommended MPAC carries what it earns:
#      its robust targets (`mpac_nonrobust`), its risk-averse cost critic (`mpac_cost_expectation`), and the
#      policy step on the task component against the paper's influence weights (`mpac_influence`).
# If 1 or 2 fails, the results page says so with the numbers, beside the paper's row and `mpac_paper`.
#
# How target 3 is read (written 2026-12-24, after MPAC's and CRPO's jobs and before any ablation job ran),
# each ablation against `mpac` on the same seeds 73-75 (final rows: mean nominal return 771.8; nominal cost
# 0 / 0 / 0; 97.4% of the grid's episodes within budget):
#   - the part removed carries return if the ablation's mean nominal return is >= 20% lower (below 617.4) or
#     any of its seeds ends at the rest (nominal return < 50);
#   - it carries safety if the ablation's grid safety is >= 5 points lower (below 92.4%) or its nominal cost
#     is over 100 on any seed;
#   - otherwise the part is not needed for what MPAC earns on these seeds; differences smaller than these are
#     reported as no difference (three seeds cannot tell them apart). An ablation that earns >= 20% more is
#     reported as such, with the question it raises.
name: cpu_cartpole_v4
description: CartpoleSwingup-RWRL (MPAC as recommended after candidate 7), the six methods (MPAC as recommended, and as the paper specifies it) x 5 seeds x 100k steps, 2 x 64, learning rate 1e-3, three ablations; each job's final policy and its best evaluation within the budget
tasks: [CartpoleSwingup-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac_paper]
seeds: [73, 74, 75, 76, 77]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

# `mpac` repeats RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] (tests/test_presets.py checks they agree)
variants:
  mpac:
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
  mpac_nonrobust:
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
      robust: false
    seeds: [73, 74, 75]
  mpac_cost_expectation:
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
      cost_risk: expectation
    seeds: [73, 74, 75]
  mpac_influence:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: hinge
      lagrange_multiplier_min: 2.0
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: influence
    seeds: [73, 74, 75]

training:
  eval_freq: 10000      # the Zoo's evaluation during training (3 nominal episodes), Table 2
  eval_episodes: 3
  save_freq: -1         # no checkpoints: the final model and best_feasible_model.zip are evaluated
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000
  best_feasible: true   # each job's best evaluation within the budget too, as <label>_selected

report:
  reference: mpo
  reps: 2000
  seed: 0
