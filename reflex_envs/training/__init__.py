"""Training Stable-Baselines3 baselines on reflex-envs ids: the library behind ``reflex-train``
(and ``scripts/train_rl.py``).

* :mod:`~reflex_envs.training.config`: the command-line flags and what they make (wrappers,
  algorithm keyword arguments); no Stable-Baselines3.
* :mod:`~reflex_envs.training.run`: vectorised envs, the model, training, the run's JSON.
* :mod:`~reflex_envs.training.evaluate`: the final evaluation on the raw env next to baselines.
* :mod:`~reflex_envs.training.cli`: ``main(argv)``.

Stable-Baselines3 and torch (the ``rl`` extra) are imported by ``run`` and by ``cli.main`` only.
"""
