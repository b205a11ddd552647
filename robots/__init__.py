"""URDF files shipped with nnac, installed as the package data ``nnac._robots``."""
