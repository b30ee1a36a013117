"""Gymnasium environments of the three virtual twins (``pip install "flexlab[gym]"``).

Importing this package registers

* ``flexlab/RotaryFlexibleLink-v0``
* ``flexlab/RotaryFlexibleJoint-v0``
* ``flexlab/LinearFlexibleJoint-v0``

so that ``gymnasium.make("flexlab/RotaryFlexibleLink-v0")`` works (or, without the
import, ``gymnasium.make("flexlab.gym:flexlab/RotaryFlexibleLink-v0")``).  Keyword
arguments of :class:`~flexlab.gym.env.TwinEnv` pass through ``make``.  See
docs/gym.md for the observations, actions, rewards and episodes.
"""

from __future__ import annotations

from flexlab.errors import MissingDependencyError

try:
    import gymnasium
except ImportError:  # pragma: no cover - exercised without the extra
    raise MissingDependencyError('the Gymnasium environments need gymnasium: pip install '
                                 '"flexlab[gym]"') from None

from flexlab.gym.env import TwinEnv
from flexlab.gym.policy import LabPolicy

__all__ = ["ENV_IDS", "LabPolicy", "TwinEnv", "register_envs"]

#: Environment id -> lab id.
ENV_IDS = {"flexlab/RotaryFlexibleLink-v0": "rotary-flexible-link",
           "flexlab/RotaryFlexibleJoint-v0": "rotary-flexible-joint",
           "flexlab/LinearFlexibleJoint-v0": "linear-flexible-joint"}


def register_envs() -> None:
    """Register the environments with Gymnasium (done on import; repeat calls are no-ops)."""
    for env_id, lab in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="flexlab.gym.env:TwinEnv",
                               kwargs={"lab": lab}, disable_env_checker=False)


register_envs()
