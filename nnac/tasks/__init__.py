"""Task signals: the Cartesian task (x, J, J̇ of the tool) and strategy 2's augmented task with its
redundancy criteria (``nnac.tasks.criteria``), built from the robot's kinematics only.
"""
