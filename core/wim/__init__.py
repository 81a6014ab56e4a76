"""Weighing the traffic of a continuous record (bridge weigh-in-motion of a real installation).

A B-WIM installation records continuously: vehicles arrive at unknown times in several lanes,
sometimes two on the span at once; axle detectors report only where and when an axle passed (or
there are none, and the axles are found from the bridge's own sensors); strain gauges carry
offsets and drift with temperature; cars cross too and are counted, not weighed. This package
turns such a record into a per-vehicle table:

* :mod:`~core.wim.record`: the continuous record (:class:`StreamRecord`: channels on one uniform
  clock, unlabelled detector hits); :mod:`~core.wim.formats`: its CSV and HDF5 files and chunked
  reading (windows in bounded memory);
* :mod:`~core.wim.traffic`, :mod:`~core.wim.stream`: a simulated traffic stream (Poisson arrivals in
  each lane, trucks and cars, every vehicle simulated with all others on the bridge) with its truth;
* :mod:`~core.wim.baseline`, :mod:`~core.wim.events`: offsets and drift removed, vehicle events
  found and grouped;
* :mod:`~core.wim.axles`, :mod:`~core.wim.record_axles`, :mod:`~core.wim.lateral`: axle count,
  spacings, speed, lane and lateral position of each vehicle, from detector hits or from the records;
* :mod:`~core.wim.weigh`, :mod:`~core.wim.report`: each event identified, intervals, the vehicle
  table and the traffic report.

Imports everything below it (up to ``core.cases``); the stream accuracy study in
``core.studies`` builds on it.
"""
