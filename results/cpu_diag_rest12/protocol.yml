# Screen 12 of "why MPAC rests" (docs/rest_trap.md): where between the scalar CRPO and the third candidate
# the return is lost. On seed 45 at 100k steps the scalar CRPO returned 319.7 at the nominal pole length
# and the third candidate (protocols/cpu_cartpole_candidate3.yml) 93.1, both at cost 0. They differ in two
# blocks: the constraint (CRPO's switch on replay states vs the PID Lagrangian on recent states with the
# per-component penalty) and the reward side (one scalar critic, expectation, the real next state vs three
# component critics with the paper's risk measures over 5 perturbed next states, mixed by the influence
# weights). Written while screens 10-11 (seed 48) were at 50-60k steps, both below 100 there.
#
# Two rungs of a ladder from CRPO to the third candidate, each one block:
# - scalar_pid: the scalar CRPO (one critic, expectation, no perturbations) with the third candidate's
#   constraint instead of the switch: safety "lagrangian" on recent states, lagrangian_pid [1, 1e-4, 0]
#   (the composite E-step ranks by Q - lambda Q_c: the penalty form).
# - task_only: the third candidate with fixed weights [0, 0, 1] (the task component only): its robust
#   targets (cvar_0.1 for `task`, 5 perturbed next states), its critics and constraint, no mixture.
#
# The rule, written before the jobs ran (seed 45, 100k, final nominal return = the final grid at pole
# length 1.0, 3 episodes; CRPO 319.7, third candidate 93.1):
# - scalar_pid >= 250 with cost <= 100: the constraint side costs little; < 150: the PID Lagrangian itself
#   holds the return down (the fix is on the constraint side).
# - task_only >= 250: the robust task critic learns the balance, and the return is lost in the mixture of
#   the components (the decomposition); < 150 while scalar_pid >= 250: the robust targets / task head's
#   risk measure cost the return.
# One seed each: a lead for the next candidate, not a result.
#
#   python scripts/reproduce.py protocols/diag_rest12.yml -o results/cpu_diag_rest12 --n-jobs 2
name: diag_rest12
description: why MPAC rests, screen 12 - the ladder from CRPO to the third candidate (constraint block, reward block), seed 45, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: seed 45's CRPO is results/cpu_cartpole_candidate3's (319.7), not rerun here
seeds: [45]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  scalar_pid:
    algo: crpo
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      lagrangian_pid: [1.0, 1.0e-4, 0.0]
  task_only:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [1.0, 1.0e-4, 0.0]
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
