"""Sweeps: a grid of scenarios run on Dask, their results table resumed and reported."""
