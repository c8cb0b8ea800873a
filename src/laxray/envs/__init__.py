"""The Gymnasium door: ``laxray/ShelfSearch-v0`` and its continuous variant, and agents that
play the toolkit's policies on them."""

from .shelf import CONTINUOUS_ENV_ID, ENV_ID, ShelfSearchContinuousEnv, ShelfSearchEnv
from .spaces import observation_from_dict, observation_space, observation_to_dict, slot_labels

__all__ = ["CONTINUOUS_ENV_ID", "ENV_ID", "ShelfSearchContinuousEnv", "ShelfSearchEnv",
           "observation_from_dict", "observation_space", "observation_to_dict", "slot_labels"]
