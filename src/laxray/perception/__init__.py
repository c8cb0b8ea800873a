"""Perception: target occupancy from an observation, history fusion, segmentation."""
