"""Bridges sampled within the case file's bounds (app/schemas/limits.py): every one the schema accepts
has its modes computed, finite and positive (no ARPACK error, no singular factor reaches a user).

``python tests/app/test_bounds_sampling.py --seconds 150 --seed 7`` samples for longer and prints the
count; the test runs 200.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
from pydantic import ValidationError

from app.schemas import BeamBridgeSchema, PlateBridgeSchema
from app.schemas.limits import LIMITS


def _log_uniform(rng, name: str) -> float:
    bound = LIMITS[name]
    lo = max(bound.lo, 1e-300)
    return float(math.exp(rng.uniform(math.log(lo), math.log(bound.hi))))


def _bridge(rng):
    """A beam or a plate, every number log-uniform within its bound, with bearings and restraint or not."""
    if rng.random() < 0.5:
        data = {"kind": "plate", "length": _log_uniform(rng, "span"), "width": _log_uniform(rng, "deck_width"),
                "thickness": _log_uniform(rng, "thickness"), "density": _log_uniform(rng, "density"),
                "elastic_modulus": _log_uniform(rng, "elastic_modulus"), "n_modes": 3,
                "mesh": {"nx": int(rng.integers(2, 40)), "ny": int(rng.integers(1, 20))}}
        schema = PlateBridgeSchema
    else:
        data = {"kind": "beam", "length": _log_uniform(rng, "span"),
                "flexural_rigidity": _log_uniform(rng, "flexural_rigidity"),
                "mass_per_length": _log_uniform(rng, "mass_per_length"), "n_modes": 5}
        schema = BeamBridgeSchema
    if rng.random() < 0.3:
        data["bearing_stiffness"] = _log_uniform(rng, "bearing_stiffness")
    if rng.random() < 0.3:
        data["support_rotational_stiffness"] = _log_uniform(rng, "bearing_stiffness")
    return schema, data


def sample(seed: int, count: int | None = None, seconds: float | None = None) -> tuple[int, int, list]:
    """(bridges accepted, refused by the schema, failures: (data, error)) over ``count`` samples or ``seconds``."""
    from core import modal_model

    rng = np.random.default_rng(seed)
    accepted = refused = 0
    failures = []
    t0 = time.monotonic()
    while (count is None or accepted + refused < count) and (seconds is None or time.monotonic() - t0 < seconds):
        schema, data = _bridge(rng)
        try:
            spec = schema.model_validate(data).to_core()
        except ValidationError:
            refused += 1
            continue
        accepted += 1
        try:
            freqs = np.asarray(modal_model(spec).frequencies_hz)
            if not (np.all(np.isfinite(freqs)) and np.all(freqs > 0)):
                failures.append((data, f"frequencies {freqs}"))
        except Exception as exc:  # noqa: BLE001 - what the test counts
            failures.append((data, f"{type(exc).__name__}: {exc}"[:200]))
    return accepted, refused, failures


def test_bridges_within_the_bounds_have_their_modes():
    accepted, refused, failures = sample(seed=0, count=200)
    assert accepted > 100, (accepted, refused)
    assert failures == []


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    accepted, refused, failures = sample(args.seed, seconds=args.seconds)
    print(f"{accepted} bridges accepted, {refused} refused by the schema, {len(failures)} eigen-solve failures")
    for data, error in failures[:20]:
        print(data, error)
