"""reflex-envs: Gymnasium environments for tactile-reactive grasp adjustment.

Importing the package registers the environments; nothing else happens here.
"""

from reflex_envs.registration import register_envs

__version__ = "0.1.0"

register_envs()
