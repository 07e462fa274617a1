# The second rest-trap candidate of docs/rest_trap.md at the CPU table's full length, before it may
# become MPAC's default: per-component E-steps (MO-MPO) with a preference for the task component
# (component_kl_epsilons [0.01, 0.01, 0.1]: the task head's E-step KL bound 10x the two shaping
# heads'), the Lagrangian on the newest transitions; the paper's influence weights, robust targets and
# risk measures otherwise. Chosen by screen 6 (scripts/rest_intervention.py on one model at the rest,
# seed 22): the arm `prefer_task` (these settings loaded onto the model at rest) left the rest (45.4 / 0
# at 60k, 218.7 / 36 at 70k), where the paper's weighting, equal fixed weights, normalized influence,
# non-robust targets and per-component E-steps with equal bounds did not.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate2.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate2.yml -o results/cpu_cartpole_candidate2 --n-jobs 2
#
# Seeds 40-42: none of the CPU tables' (10-14), the selection's (0-5), the screens' (20-21), the first
# candidate's (22-24) or the confirmation table's (30-34). The scalar CRPO runs beside it.
#
# The rule, written before any of these jobs ran: the candidate becomes MPAC's recommended
# configuration (the label `mpac` of the next CPU table; the paper's keeps `mpac_paper`) if, at the
# nominal pole length on seeds 40-42 (the decision waits for all three), (a) its mean return is at
# least 1.3 x CRPO's on the same seeds, (b) its episode cost is <= 100 on at least 2 of the 3 seeds and
# (c) no seed returns below 50 (at rest). Otherwise MPAC's defaults stay the paper's, and the results
# page says what it did. (Any seed that fails (c) decides it early, as seed 22 did for the first.)
name: cpu_cartpole_candidate2
description: MPAC with MO-MPO's task preference and the Lagrangian on recent states vs CRPO, 100k steps, seeds 40-42
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [40, 41, 42]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_prefer:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]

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
