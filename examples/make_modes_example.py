"""Regenerate ``examples/modes_example.json``, a small modes file in the ``axleload.modes/1`` format.

The modes come from the built-in Kirchhoff slab model (a 12 m × 8 m, 0.3 m thick concrete slab,
simply supported at both ends, long edges free), sampled on a deliberately coarse 13 × 5 grid of
deck points, so that the file stays small enough to read. It shows what an export from an FE
program should look like; see ``docs/modal-format.md``.

Run from the repository root::

    .venv/bin/python examples/make_modes_example.py [output.json|.csv|.npz]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script without installing the package

from core.bridge.modal_file import read_modes, write_modes  # noqa: E402
from core.cases.presets import paper_slab  # noqa: E402

SLAB = paper_slab(n_modes=5, nx=24, ny=16)
X = np.linspace(0.0, SLAB.length_m, 13)  # every 1 m along the span
Y = np.linspace(0.0, SLAB.width_m, 5)  # every 2 m across


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else ROOT / "examples" / "modes_example.json"
    model = SLAB.build()
    write_modes(model, out, X, Y)
    back = read_modes(out)
    freqs = ", ".join(f"{f:.2f}" for f in back.frequencies_hz)
    sys.stdout.write(f"wrote {out}: {back.n_modes} modes ({freqs} Hz) on a {Y.size}×{X.size} grid\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
