"""The ``laxray`` command (:func:`main`); one module per command family, :mod:`.common` shared.

Nothing outside this package imports it.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
