"""The command-line jobs, one module per job, each with ``main(argv) -> int`` (exit status).

They are the wheel's console scripts (``[project.scripts]`` in pyproject.toml) and the files in
``scripts/`` are thin wrappers of the same ``main``, for a checkout. Importing this package
defaults ``MUJOCO_GL`` to ``egl`` where there is no display, before any job imports MuJoCo, so
that the jobs render headless.
"""

from reflex_envs.rendering import default_to_headless

default_to_headless()
