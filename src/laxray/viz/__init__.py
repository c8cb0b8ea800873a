"""Figures: the demo picture, occupancy figures, the shelf from above (:mod:`.figures`), and every
step of a search as the paper's Fig. 6 (:mod:`.episode`)."""

from .figures import (
    DEMO_DPI,
    DEMO_FIGSIZE,
    OCCUPANCY_DPI,
    OCCUPANCY_FIGSIZE,
    P_COLORS,
    P_STRIP_FRACTION,
    demo_figure,
    draw_P,
    occupancy_figure,
    save_figure,
    segmentation_colors,
    segmentation_image,
    topdown,
)

__all__ = ["DEMO_DPI", "DEMO_FIGSIZE", "OCCUPANCY_DPI", "OCCUPANCY_FIGSIZE", "P_COLORS",
           "P_STRIP_FRACTION", "demo_figure", "draw_P", "occupancy_figure", "save_figure",
           "segmentation_colors", "segmentation_image", "topdown"]
