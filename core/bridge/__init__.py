"""Bridge models, given by their modes: the closed-form simply supported beam, the thin-plate
finite-element slab, and the user's own FE modes on a grid; the deck's extent (the one "on the
deck" rule), the disk cache of built models, and model error (a perturbed copy of a model).

Imports the foundation and ``core.vehicles`` (the tyre's contact patch, which the plate averages
its fields over); everything that computes a response builds on it.
"""
