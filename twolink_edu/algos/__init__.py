"""The learners: ``ddpg`` (with action or parameter noise), ``a3c``, ``ppo`` (PPO and DPPO).

Each has the same surface: ``Config`` (defaults = the paper's §6.2), ``train(env, cfg, seed=...,
episodes=... | total_steps=...)`` returning an agent with ``act(obs)`` and ``history``.
"""
