# Screen 10 of "why MPAC rests" (docs/rest_trap.md): the third candidate (protocols/cpu_cartpole_candidate3.yml)
# stayed out of the rest on seed 45 but returned 93 at the nominal pole length where CRPO returned 320: it
# swung without balancing for most of the run, the influence weights near uniform (task 0.28-0.30). The
# hypothesis: the decomposed objective still pulls the policy step towards the shaping components
# (`smooth_centered` pays for stillness), and the task head's KL bound of 10x the others' is too weak a
# preference to let the task reward lead. On RestTrap (tests/test_rest_trap_toy.py) the goal is reached
# with the shaping heads at 0.001 against the task's 0.1. One change from the third candidate:
# component_kl_epsilons {"task": 0.1, "*": 0.001} (MO-MPO's preference, Abdolmaleki et al. 2020: a
# component's KL bound sets its share of the policy step).
#
# One new seed, 48 (none of 0-24, 30-34, 40-47), the CPU table's settings, 80k steps (not 100k: a 100k job
# takes about 2.4 h here, more than this session leaves; at 80k the third candidate was at 91 on seed 45
# and CRPO at 235).
#
# The rule, written before the job ran: the stronger preference is worth a candidate protocol (new seeds,
# beside CRPO, the second candidate's rule) if seed 48's final nominal return at 80k (the final grid at
# pole length 1.0, 3 episodes) is >= 200 with episode cost <= 100, more than twice the third candidate's
# 91-93 on seed 45 (its 80k evaluation and its final grid at 100k; CRPO on seed 45: 235 at 80k, 320 final). It fails if that return is
# below 150. Between the two it is undecided and a second new seed decides. One seed: a lead, not a result.
#
#   python scripts/reproduce.py protocols/diag_rest10.yml -o results/cpu_diag_rest10 --n-jobs 1 --methods mpac_task_pref
name: diag_rest10
description: why MPAC rests, screen 10 - the third candidate with a stronger task preference, seed 48, 80k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control, not run in this screen (CRPO's seed-45 and CPU-table returns are the reference)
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
  mpac_task_pref:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: {task: 0.1, "*": 0.001}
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
