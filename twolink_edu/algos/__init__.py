"""The learners: ``ddpg`` (with action or parameter noise), ``a3c``, ``ppo`` (PPO and DPPO).

Each has the same surface, declared in :mod:`twolink_edu.algos.registry` (``Learner``): ``Config``
(defaults = the paper's §6.2), ``Agent``, and ``train(env, cfg, seed=..., episodes=... | total_steps=...)``
returning an agent with ``act(obs)`` and ``history``; DDPG and PPO add ``train_seeds`` (a stack of seeds).
"""

from twolink_edu.memory import keep_freed_memory

keep_freed_memory()  # every process that learns keeps its freed temporaries for reuse (twolink_edu.memory)
