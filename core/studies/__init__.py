"""Studies that run many cases and return data: the paper's Table 2 and the accuracy study over
simulated traffic (COST 323), with its settings (field_setting: lateral positions, absolute sensor
noise), the dynamic skill (skill) and the static weights' intervals (intervals).

The top layer below the public API: it may import any engine package.
"""
