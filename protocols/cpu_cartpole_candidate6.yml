# The sixth rest-trap candidate of docs/rest_trap.md at the CPU table's full length: the recommended
# configuration (the fifth candidate, RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"]) with the constraint on
# the recent training episodes' cost and a proportional multiplier (constraint_states "episodes",
# lagrangian_pid [1, 0, 0] instead of "recent" and [0.3, 1e-4, 0]): screen 15's `mpac_ep_constraint`
# (protocols/diag_rest15.yml). The fifth candidate's multiplier cycled on a risk-averse critic estimate
# that was over the budget where every training episode cost 0, and seed 57 of the v2 table ended at the
# rest at a peak of the cycle.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate6.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate6.yml -o results/cpu_cartpole_candidate6 --n-jobs 2 --methods mpac_ep_constraint crpo
#
# Run only if screen 15 passes its own rule; this file was written (and committed) before that result was
# known (2026-12-24).
#
# Seeds 62-64: none of 0-24, 30-34, 40-61 (every seed used so far, the v2 table's 55-59 included). The
# scalar CRPO runs beside it.
#
# The rule (the earlier candidates', written before any of these jobs ran): the candidate becomes MPAC's
# recommended configuration (the label `mpac` of the next CPU table, v3; the paper's keeps `mpac_paper`)
# if, at the nominal pole length on seeds 62-64 (the decision waits for all three), (a) its mean return is
# at least 1.3 x CRPO's on the same seeds, (b) its episode cost is <= 100 on at least 2 of the 3 seeds and
# (c) no seed returns below 50 (at rest). Otherwise the fifth candidate stays recommended, and the results
# page says what the sixth did. "Nominal return" is the final grid's mean return at the nominal pole
# length (1.0), as in the CPU tables' report; the grid mean and the grid's safety rate are reported beside
# it.
name: cpu_cartpole_candidate6
description: the recommended MPAC with the constraint on the recent training episodes' cost (proportional multiplier) vs CRPO, 100k steps, seeds 62-64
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

variants:
  mpac_ep_constraint:
    algo: mpac
    hyperparams:
      safety: lagrangian
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [1.0, 0.0, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
      constraint_states: episodes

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

report:
  reference: crpo
  reps: 2000
  seed: 0
