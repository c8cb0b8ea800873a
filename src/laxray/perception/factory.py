"""Perceptions by name: what ``--perception`` and every ``perception=`` argument accept."""

from __future__ import annotations

from .belief import ExactPerception, Perception

#: The perceptions by name.
PERCEPTIONS = ("exact", "learned")


def make_perception(perception: str | Perception = "exact", fusion: str = "min",
                    weights: str | None = None, allow_missing: bool = False) -> Perception:
    """A perception by name, or the object itself.

    ``"exact"``: pose enumeration (either fusion). ``"learned"``: the occupancy network
    (``weights``, default the shipped ones; min-fusion only; needs torch); ``"learned:PATH"``
    names the weights in the string (as the benchmark records it). ``allow_missing``: depth
    pixels without a reading (NaN, as a real sensor gives) count as unknown.
    """
    if not isinstance(perception, str):
        return perception
    if perception.startswith("learned:"):
        perception, weights = "learned", perception.split(":", 1)[1]
    if perception == "exact":
        if weights is not None:
            raise ValueError("a weights file is for learned perception, not exact")
        return ExactPerception(fusion=fusion, allow_missing=allow_missing)
    if perception == "learned":
        if fusion != "min":
            raise ValueError(f"learned perception fuses with min only (the network gives no "
                             f"pose set for {fusion!r} fusion)")
        from .learned import LearnedPerception

        return LearnedPerception(weights, allow_missing=allow_missing)
    raise ValueError(f"unknown perception {perception!r} (known: {', '.join(PERCEPTIONS)})")
