"""The command line: ``nnac run``, ``replay``, ``compare``, ``sweep`` and ``info``."""
