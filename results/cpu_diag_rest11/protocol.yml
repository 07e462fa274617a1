# Screen 11 of "why MPAC rests" (docs/rest_trap.md), beside screen 10 on the same seed 48 and machine.
# Before any result of screen 10, `inspect_influence.py --e-step --mixture-bounds` on the third candidate's
# final model (seed 45) measured how far its policy step moves the policy's mean, and in which direction,
# against the task head's own E-step (KL 0.1: what the scalar CRPO's E-step does), over 1000 states of its
# own episode:
#   the task head alone (KL 0.1)             mean shift 0.126, cos with the task's own shift +1.00
#   the mixture, bounds [0.01, 0.01, 0.1]    0.066, cos +0.52  (the third candidate)
#   the mixture, {task: 0.1, "*": 0.001}     0.066, cos +0.59  (screen 10)
#   the mixture, {task: 1.0, "*": 0.001}     0.109, cos +0.86
# (at CRPO's states: 0.126; 0.093 / +0.70; 0.086 / +0.74; 0.135 / +0.82). The mixture sum_i phi_i q_i fits
# the task's improved distribution with weight phi_task (0.27 on average here), the rest near the old
# policy, so a small bound on the shaping heads does not give the task the scalar method's step: its move
# along the task's direction is 0.034 (third candidate) and 0.039 (screen 10) against 0.126. The
# hypothesis: the decomposed policy step learns the swing-up slowly because the task moves the policy a
# third as far per update as in CRPO; a task bound of 1.0 (the shaping heads at 0.001) gives it 0.093.
# One change from screen 10: component_kl_epsilons {task: 1.0, "*": 0.001}.
#
# Seed 48 (screen 10's), 80k steps, the CPU table's settings. The prediction, written while screen 10
# ran and before any of its evaluations past 20k were read: screen 10 returns about what the third
# candidate did (its task step is nearly the same).
#
# The rule, written before the job ran (screen 10's): worth a candidate protocol (new seeds, beside CRPO,
# the second candidate's rule) if seed 48's final nominal return at 80k (the final grid at pole length
# 1.0, 3 episodes) is >= 200 with episode cost <= 100; it fails if that return is below 150. Between
# the two it is undecided and a second new seed decides. One seed: a lead, not a result.
#
#   python scripts/reproduce.py protocols/diag_rest11.yml -o results/cpu_diag_rest11 --n-jobs 1 --methods mpac_task_step
name: diag_rest11
description: why MPAC rests, screen 11 - the task's KL bound raised to give it the scalar method's step, seed 48, 80k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control, not run in this screen
seeds: [48]
n_timesteps: 80000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_task_step:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: {task: 1.0, "*": 0.001}
      cost_e_step: penalty
      lagrangian_pid: [1.0, 1.0e-4, 0.0]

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
