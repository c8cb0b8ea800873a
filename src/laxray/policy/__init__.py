"""Search policies: the paper's Uniform, DAR and DER-n, and ``reveal``, registered by name.

Importing the package imports every policy module, and each registers itself where it is
defined (:func:`laxray.policy.base.register`): :func:`make_policy` and :func:`available` then
know them all. A new policy is a module here with a ``@register("name")`` factory, and one line
below.
"""

from . import dar, der, endgame, foresight, reveal, uniform  # noqa: F401 - each registers its policies
from .actions import Action, candidates, predict
from .base import Policy, available, make_policy, register

__all__ = ["Action", "Policy", "available", "candidates", "make_policy", "predict", "register"]
