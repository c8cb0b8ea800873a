"""Search policies: Uniform, DAR, DER-n, registered by name."""

from .actions import Action, candidates, predict
from .base import Policy, available, make_policy, register

__all__ = ["Action", "Policy", "available", "candidates", "make_policy", "predict", "register"]
