# Screen 9 of "why MPAC rests" (docs/rest_trap.md): screen 8 (protocols/diag_rest8.yml: the second candidate
# with cost_e_step="penalty") kept seed 43 moving within the budget longer (151, 145, 102 at 30k-50k, cost 0
# at 40k-50k) and then fell (16.9 at 60k, 25.5 at 70k) while the cost estimate was under the budget: the
# estimate went from 10.7 (50k) to 8.3, 6.0, 4.3 and 3.6 (70k) while the multiplier came down only from
# 10.7 to 9.1, 6.3, 3.9 and 1.2. Adam on the multiplier loss is a pure integral controller: lambda rises
# for as long as the constraint is violated and takes as long to come down, so the policy is held back long
# after its cost has fallen (Stooke et al. 2020). The PID Lagrangian's proportional term answers the
# current violation and is gone once the estimate is under the budget, so a small integral gain suffices.
# One change from screen 8: lagrangian_pid (K_P 1.0: a violation of 4, the estimate at 14 against 10, gives
# lambda 4 at once; K_I 1e-4 per update: +0.2 per 500-update block at that violation, less than half
# Adam's ~0.5; K_D 0). The same seed 43 on the same machine, so that the two screens pair; one seed, a lead.
#
# 70k steps (not 100k): screen 8 had fallen by 60k (16.9 at 60k, 25.5 at 70k), and a 100k job would not
# finish within this session. The rule, written before the job ran: the PID Lagrangian is worth a candidate
# protocol on new seeds (at 100k) if seed 43 returns >= 50 at both 60k and 70k (3 nominal episodes) with
# cost <= 100 at 70k; it fails if the return is below 50 at both 60k and 70k.
#
#   python scripts/reproduce.py protocols/diag_rest9.yml -o results/cpu_diag_rest9 --n-jobs 1 --methods mpac_penalty_pid
name: diag_rest9
description: why MPAC rests, screen 9 - screen 8 with the PID Lagrangian, seed 43, 70k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it
seeds: [43]
n_timesteps: 70000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_penalty_pid:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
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
