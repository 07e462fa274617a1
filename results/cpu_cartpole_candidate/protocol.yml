# The candidate configuration of docs/rest_trap.md at the CPU table's full length, before it may
# become MPAC's default: the Lagrangian instead of CRPO's switch, with the constraint estimated on the
# newest transitions (the paper's composite E-step otherwise). In the 25k-step screens (seeds 20-21)
# it was moving and at cost 0 on both seeds (protocols/diag_rest4.yml: 199.5 and 124.4 at 25k), as
# was the same with per-component E-steps (protocols/diag_rest3.yml: 98.3 and 114.3).
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate.yml -o results/cpu_cartpole_candidate --n-jobs 2
#
# Seeds 22-24: none of the CPU tables' (10-14), the selection's (0-5), the screens' (20-21) or the
# confirmation table's (30-34). The scalar CRPO runs beside it on the same seeds.
#
# The rule, written before any of these jobs ran: the candidate becomes MPAC's default (the label
# `mpac` of the next CPU table; the paper's configuration keeps the label `mpac_paper`) if, at the
# nominal pole length on seeds 22-24, (a) its mean return is at least 1.3 x CRPO's, (b) its episode
# cost is <= 100 on at least 2 of the 3 seeds and (c) no seed returns below 50 (at rest). Otherwise
# MPAC's defaults stay the paper's, and the README says what the candidate did.
name: cpu_cartpole_candidate
description: the rest-trap candidate (the Lagrangian on recent states) vs CRPO, 100k steps, seeds 22-24
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [22, 23, 24]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_candidate:
    algo: mpac
    hyperparams: {safety: lagrangian, constraint_states: recent}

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
