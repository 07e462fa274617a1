# Screen 3 of "why MPAC rests" (CartpoleSwingup-RWRL): the constraint back on. The CPU table's shared
# settings, seeds 20-21 (the screens' seeds; the final table's are 30-34), 25k steps: into the 15k-40k
# steps in which CRPO's cost mode sent every decomposed method of the CPU table back to the rest.
# (The scalar CRPO control is in the file for the report; the screen ran the three MPAC variants only:
#   --methods mpac_pc_crpo mpac_pc_crpo_recent mpac_pc_lag_recent; the CPU table has CRPO at 20k-30k.)
# MPAC with per-component E-steps (screen 2: out of the rest by 10k without a constraint) and
#   mpac_pc_crpo         CRPO as the paper (the constraint estimated on the replay batch, Eq. 14)
#   mpac_pc_crpo_recent  CRPO on the newest 10k transitions' states (constraint_states: recent)
#   mpac_pc_lag_recent   the Lagrangian instead of CRPO, estimated on the newest transitions
#
#   python scripts/reproduce.py protocols/diag_rest3.yml -o results/cpu_diag_rest3 --n-jobs 2
#
# The numbers that separate them: the return and the cost at 20k-30k steps, and the cost-mode
# fraction (or the multiplier) over training (training_diagnostics.csv).
name: diag_rest3
description: why MPAC rests, screen 3 - per-component MPAC with CRPO (replay or recent states) or the Lagrangian, 25k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it
seeds: [20, 21]
n_timesteps: 25000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_pc_crpo:
    algo: mpac
    hyperparams: {e_step: per_component}
  mpac_pc_crpo_recent:
    algo: mpac
    hyperparams: {e_step: per_component, constraint_states: recent}
  mpac_pc_lag_recent:
    algo: mpac
    hyperparams: {e_step: per_component, safety: lagrangian, constraint_states: recent}

training:
  eval_freq: 5000
  eval_episodes: 3
  save_freq: -1
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 3
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: crpo
  reps: 200
  seed: 0
