# Why MPAC rests, screen 13 (docs/rest_trap.md): does the constraint make the fourth candidate fall at the
# end of seed 49, and does a damped PID Lagrangian keep it out?
#
# The fourth candidate (protocols/cpu_cartpole_candidate4.yml: MPAC's critics, the per-component penalty
# E-step, the policy step on the task component alone, the PID Lagrangian on recent states with
# K_P = 1, K_I = 1e-4) swung at 300-456 on seed 49 for much of the run and ended at the rest (3.4 at the
# nominal pole length), its multiplier rising twice (0 -> 4.7 at 70k-76k, 0 -> 3.6 at 88k-92k) while the
# cost estimate on recent states went 5 -> 14 -> 7 -> 12.5 around the discounted budget of 10, and the
# policy's own evaluation episodes cost 0 from 60k on. Runs are deterministic on these machines, so seed
# 49's fall is a fixed target. Two rungs, one change each from the fourth candidate:
#
# - `task_free`: no constraint (`safety=None`, so no cost term in the E-step either; the cost critic is
#   still trained and logged). Does seed 49 fall without any constraint?
# - `task_kp01`: the proportional gain ten times smaller (`lagrangian_pid=[0.1, 1e-4, 0]`): the
#   multiplier follows the integral of the violation (time scale ~10k steps) instead of each update's
#   estimate, whose batch-to-batch swings K_P = 1 passes into lambda at once.
#
#   python scripts/reproduce.py protocols/diag_rest13.yml -o results/cpu_diag_rest13 --n-jobs 2 --methods task_free task_kp01
#
# The rule, written before either job ran ("nominal" = the final grid's mean return at pole length 1.0,
# the grid mean beside it):
# - `task_free` >= 250 nominal: seed 49 does not fall without the constraint, so the constraint makes the
#   fall; < 150: it falls anyway, the constraint is not the cause (damping it cannot be the fix).
# - `task_kp01` >= 250 nominal at cost <= 100: the damped PID Lagrangian becomes the fifth candidate, run
#   on new seeds 52-54 beside CRPO with the earlier candidates' rule (protocols/cpu_cartpole_candidate4.yml);
#   < 150: a smaller K_P alone does not keep seed 49 out of the rest.
# - Between 150 and 250: no decision from this seed; the next screen says why in its own file.
name: diag_rest13
description: why MPAC rests, screen 13 - the fourth candidate without a constraint and with a ten times smaller K_P, seed 49, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control is the fourth candidate's seed 49 (results/cpu_cartpole_candidate4: 3.4); CRPO not rerun here
seeds: [49]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  task_free:
    algo: mpac
    hyperparams:
      safety: null
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
  task_kp01:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.1, 1.0e-4, 0.0]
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

report:
  reference: crpo
  reps: 2000
  seed: 0
