"""Learned occupancy: training data from FOSS, the network, its training and its weights; and
the oracle-labelled training data of REVEAL's risk model (:mod:`laxray.learn.risk`, no torch).

Everything that needs torch imports it through :func:`require_torch`, so that the core install
works without it and asking for the network says how to get it.
"""

from __future__ import annotations

from typing import Any

INSTALL_HINT = "pip install 'laxray[learn]' (or: pip install torch==2.13.0)"


class TorchMissing(ImportError):
    """torch is needed for the learned occupancy but is not installed."""


def require_torch() -> Any:
    """The ``torch`` module, or :class:`TorchMissing` naming how to install it."""
    try:
        import torch
    except ImportError:
        raise TorchMissing(f"learned perception needs torch, which is not installed: "
                           f"{INSTALL_HINT}") from None
    return torch
