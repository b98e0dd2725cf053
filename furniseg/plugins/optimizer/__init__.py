"""Optimizers of the selection: choose entries of a weighted pool minimising the energy."""
