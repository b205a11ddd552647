"""The simulated plant and the run: torques applied to the ground-truth dynamics, sensors and the
velocity observer, the log of a run and its verdict.
"""
