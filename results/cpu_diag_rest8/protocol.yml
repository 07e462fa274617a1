# Screen 8 of "why MPAC rests" (docs/rest_trap.md): the second candidate (protocols/cpu_cartpole_candidate2.yml)
# left the rest and came back to it between 50k and 70k steps on seeds 40 and 41. Its diagnostics point
# at how the cost enters the per-component E-steps: the cost has its own KL-bounded E-step, mixed in
# with weight lambda / (1 + lambda) whatever the size of the cost. On seed 41 at 48k-56k (return 273 at
# 50k, the cost estimate 7-11 against the discounted budget of 10) lambda was 0.38-0.59, so the cost's
# improved distribution (bound 0.1, towards the rest) had 27-37% of the M-step's target against the
# task head's ~18% (phi_task 0.25 of the rest), and the policy went to the rest with lambda decaying.
# cost_e_step="penalty" ranks each component's actions by Q_i - lambda Q_c instead (the composite
# E-step's Lagrangian taken per component): the pull scales with lambda and the cost-Q's differences.
# One change from the second candidate, new seeds 43-44 (none of the tables', screens' or candidates'),
# full length; a screen, not the table (its seeds are used while choosing).
#
# (A first version of this screen, the shaping heads' bounds 0.001 for a 100x preference, was stopped
# at 7k steps, before any evaluation, when the diagnostics above showed that the shaping heads' share
# of the target is near the prior already at 0.01: that change leaves the cost-vs-task split as it is.)
#
# The rule, written before the jobs ran: the penalty is worth a full candidate protocol on new seeds if
# both seeds return >= 50 at 100k steps (3 nominal episodes) with cost <= 100 on at least one; it fails
# if either seed is below 50 at both 90k and 100k.
#
#   python scripts/reproduce.py protocols/diag_rest8.yml -o results/cpu_diag_rest8 --n-jobs 1 --methods mpac_penalty
name: diag_rest8
description: why MPAC rests, screen 8 - the second candidate with the cost as a per-component Lagrangian penalty, seeds 43-44, 100k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it
seeds: [43, 44]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_penalty:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty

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
