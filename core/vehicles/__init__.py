"""Vehicles and what they run on: the vehicle models (moving force to N-axle truck), the tyre's
contact patch, road roughness and profiles, the truck population of a traffic study, and where each
axle is over time (axle paths).

The lowest layer above the foundation (``core.errors``, ``core.fileio``): it imports nothing else
from the engine. The bridge models use the tyre patch; everything above uses the vehicles.
"""
