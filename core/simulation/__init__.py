"""The forward problem: the coupled vehicle–bridge time integration (RK4 as in the paper, or
Newmark), its stability bound and compiled step loops, and the result of a run with its scores.

Imports the foundation, ``core.vehicles``, ``core.bridge`` and ``core.responses``. The
identification never imports it: inverting records needs the model, not an integrator.
"""
