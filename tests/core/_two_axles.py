"""A constructed crossing shared by the interval and band tests: two axles 4 m apart crossing a 12 m
span at 20 m/s, two stations at x = 4 and 6 m with triangular influence lines, 1 kHz for 1 s."""
import numpy as np


def two_axle_crossing():
    """``(t, x, on, H)``: times (s), axle positions (n_t, 2), on the span, influence (n_t, stations, axles)."""
    t = np.arange(0.0, 1.0, 1e-3)
    x = np.stack([-1.0 + 20.0 * t, -5.0 + 20.0 * t], axis=1)
    on = (x > 0) & (x < 12.0)
    H = np.zeros((t.size, 2, 2))
    for s, xs in enumerate((4.0, 6.0)):
        H[:, s, :] = np.where(x < xs, x * (12.0 - xs), xs * (12.0 - x)) / 12.0 * on
    return t, x, on, H
