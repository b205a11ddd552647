"""The controller side: the closed loop a real arm runs (:class:`nnac.control.loop.ClosedLoop`),
the controllers (``nnac.control.controllers``), their networks and compiled kernels, and the
stability figures of a gain set.
"""
