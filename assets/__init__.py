"""Model files of reflex-envs, installed as the package ``reflex_envs.assets``."""
