"""axleload from Python: simulate the paper's slab crossing, then identify the axle load.

Run: .venv/bin/python examples/python_api.py
"""
from core import (IdentificationSettings, NoiseSpec, RoughnessSpec, SDOFVehicle, SolverSettings, Station,
    axle_errors, axle_paths, identify, measurements_from_simulation, modal_model, presets, simulate)

slab = modal_model(presets.paper_slab(n_modes=20, nx=48, ny=32))  # 12 m × 8 m × 0.3 m, E = 210 GPa
vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1.0e6, damping_ns_m=500.0, speed_m_s=10.0,
                      lateral_position_m=2.0, start_position_m=-10.0)
stations = [Station("S1", 3.2, 2.0), Station("S2", 6.0, 2.0), Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0)]
run = simulate(slab, [vehicle], RoughnessSpec(phi0_m3=20e-6, seed=1), stations, SolverSettings())
print(f"first frequencies (Hz): {slab.frequencies_hz[:4].round(3)}")
print(f"max deflection at S5: {run.stations['S5'].deflection_m.max() * 1e3:.3f} mm")

for method, inertia in (("paper", "full"), ("crossing", "full"), ("crossing", "sensors")):
    settings = IdentificationSettings(stations=("S5",), method=method, inertia=inertia,
                                      accelerometers=("S1", "S2", "S4"), noise=NoiseSpec(level=0.05, seed=1))
    found = identify(slab, stations, measurements_from_simulation(run, settings), axle_paths([vehicle], run.time_s),
                     settings)
    axle = run.axles[0]
    full, trimmed = axle_errors(axle.position_x_m, found.axles[0].identified_force_n, axle.true_force_n,
                                slab.length_m)
    print(f"{method:>8} / inertia {inertia:<7}: error {full:5.2f} % (trimmed {trimmed:5.2f} %)")
