"""From a scenario to a prepared run: scenario files and presets, the path placed for the arm, the
start posture chosen for it, the gains derived from the URDF, and every piece built and checked.
"""
