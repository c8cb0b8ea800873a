"""Learned occupancy: training data from FOSS (the network itself needs the ``learn`` extra)."""
