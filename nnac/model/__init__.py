"""The arm: its URDF read and checked, the Pinocchio model, frame kinematics and Jacobians, the
ground-truth dynamics that serve the plant and offline tuning, the start-posture search, and the
catalog and collection of arms known by name.
"""
