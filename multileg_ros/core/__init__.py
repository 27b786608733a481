"""The pure core: model, compiled kernel, gaits, integrators, analysis, stability, sweeps.

Imports numpy, scipy and numba only (matplotlib lazily, for figures); never rclpy.
"""
