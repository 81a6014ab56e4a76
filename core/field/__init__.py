"""What a field installation adds to the idealised inverse problem: the identification model that
differs from the true bridge (model error) and its calibration with weighed trucks (scale factors,
and the supports' rotational stiffness by model updating: updating), axle
detectors and the axle paths estimated from their hits, and the COST 323 accuracy classes.

Imports everything below it (vehicles, bridge, responses, simulation, identification); the case
workflows and the studies build on it.
"""
