"""What a station sees: measuring stations and the layout checks, influence surfaces (a station's
response to a unit load anywhere on the deck) and station rows (the mode shapes of a response at
a station, the static correction, the responses to the bridge's inertia and damping forces).

Imports the foundation, ``core.vehicles`` and ``core.bridge``; never the solver or the
identification, which both build on it.
"""
