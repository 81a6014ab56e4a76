"""A continuous record's files (core.wim.formats): CSV with unlabelled hits and HDF5 read back exactly and
alike, windows in bounded memory, bad records refused naming the row, sample, hit or channel."""
import io
import tracemalloc

import h5py
import numpy as np
import pytest

from core.cases.measurements import read_records
from core.errors import CaseError
from core.wim.formats import (BLOCK_ROWS, installation_channels, iter_windows, read_stream, write_stream,
                              write_stream_csv, write_stream_h5)
from core.wim.installation import default_installation
from core.wim.record import StreamRecord, hits_array


@pytest.fixture(scope="module")
def installation():
    return default_installation()


def synthetic(n: int = 3000, dt: float = 0.002, seed: int = 0) -> StreamRecord:
    """A record of the default installation's channels: smooth bumps plus noise, and hits in both lanes."""
    rng = np.random.default_rng(seed)
    names = installation_channels(default_installation())
    t = dt * np.arange(n)
    channels = {name: 1e-5 * np.sin(0.7 * t * (j + 1)) + 1e-7 * rng.standard_normal(n)
                for j, name in enumerate(names)}
    times = np.sort(rng.uniform(0, n * dt, 40))
    hits = hits_array(rng.integers(0, 2, 40), rng.choice([-4.0, -1.0], 40), times)
    return StreamRecord(t0_s=0.0, dt_s=dt, channels=channels, hits=hits)


def test_installation_channels(installation):
    assert installation_channels(installation) == tuple(
        [f"G{i}.strain" for i in range(1, 8)] + ["E1.strain", "E2.strain"] + [f"A{i}.acceleration" for i in (1, 2, 3)])


@pytest.mark.parametrize("suffix", [".csv", ".h5"])
def test_round_trip_is_exact(tmp_path, installation, suffix):
    rec = synthetic()
    path = write_stream(rec, tmp_path / f"record{suffix}")
    back = read_stream(path, installation)
    assert back.t0_s == rec.t0_s and back.dt_s == pytest.approx(rec.dt_s, rel=1e-12)
    assert list(back.channels) == list(rec.channels)
    assert all(np.array_equal(back.channels[n], rec.channels[n]) for n in rec.channels)
    assert np.array_equal(back.hits, rec.hits)


def test_csv_and_hdf5_give_the_same_record_and_windows(tmp_path, installation):
    rec = synthetic(n=2 * BLOCK_ROWS + 123)  # several blocks
    csv_path = write_stream_csv(rec, tmp_path / "r.csv")
    h5_path = write_stream_h5(rec, tmp_path / "r.h5")
    a = list(iter_windows(csv_path, 20.0, 5.0, installation))
    b = list(iter_windows(h5_path, 20.0, 5.0, installation))
    assert len(a) == len(b) > 2
    for wa, wb in zip(a, b):
        assert wa.t0_s == pytest.approx(wb.t0_s) and wa.n_samples == wb.n_samples
        assert all(np.array_equal(wa.channels[n], wb.channels[n]) for n in rec.channels)
        assert np.array_equal(wa.hits, wb.hits)
    # Each window is the record's own window (samples and hits), and the windows cover the record.
    for w in b:
        ref = rec.window(w.t0_s, w.t0_s + w.duration_s)
        assert all(np.array_equal(w.channels[n], ref.channels[n]) for n in rec.channels)
        assert np.array_equal(w.hits, ref.hits)
    assert b[0].t0_s == 0.0 and b[1].t0_s == pytest.approx(15.0)
    assert b[-1].t0_s + b[-1].duration_s == pytest.approx(rec.duration_s)


def test_windows_of_an_hour_stay_in_bounded_memory(tmp_path):
    """An hour of 12 channels at 500 Hz (173 MB of samples) read in 30 s windows holds a few MB at a time."""
    n = 3600 * 500
    names = installation_channels(default_installation())
    # Constant channels as broadcast views: the writer streams them in blocks, nothing of 173 MB is made.
    rec = StreamRecord(t0_s=0.0, dt_s=0.002, channels={c: np.broadcast_to(np.float64(j * 1e-6), (n,))
                                                      for j, c in enumerate(names)},
                       hits=hits_array([0, 1], [-4.0, -1.0], [100.0, 3000.0]))
    path = write_stream_h5(rec, tmp_path / "hour.h5")
    tracemalloc.start()
    try:
        count = samples = 0
        hits = 0
        for w in iter_windows(path, 30.0, 2.0):
            count += 1
            samples += w.n_samples
            hits += w.hits.size
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert count == 129 and hits >= 2
    assert peak < 40e6, f"peak {peak / 1e6:.1f} MB while reading windows of an hour (173 MB of samples)"


H = "time [s],G1.strain [-],A1.acceleration [m/s2]\n"
ROWS = "0,1,2\n0.002,1,2\n0.004,1,2\n"


@pytest.mark.parametrize("text, message", [  # rows are lines of the file
    (H + "0,1,2\n0.002,1,2\n0.006,1,2\n0.008,1,2\n", "row 4: the time step must be uniform"),
    (H + "0,1,2\n0.002,nan,2\n0.004,1,2\n", "row 3: values must be finite numbers (column 'G1.strain [-]': 'nan')"),
    (H + "0,1,2\n0.002,x,2\n0.004,1,2\n", "row 3: not a number in column 'G1.strain [-]'"),
    (H + "0,1,2\n0.002,1\n0.004,1,2\n", "row 3: 2 values, the header has 3"),
    ("# hit,0,-4.0,1.0\n# hit,1,-1.0,0.5\n" + H + ROWS, "row 2: hit at t = 0.5 s listed after one at t = 1 s"),
    ("# hit,2,-4.0,1.0\n" + H + ROWS, "row 1: lane 2 does not exist (the installation has 2 lane(s)"),
    (H + ROWS + "# hit,0,nan,1.0\n", "row 5: a hit needs a lane ≥ 0 and a finite x and time"),
    ("# hit,0,1,-4.0,1.0\n" + H + ROWS, "row 1: '# hit,VEHICLE,AXLE,X_M,TIME_S' names a vehicle and an axle"),
    ("# hit,0,-4.0\n" + H + ROWS, "row 1: a hit line is '# hit,LANE,X_M,TIME_S'"),
    (H + "0,1,2\n0.002,1,2\n", "needs a header and at least 3 rows of data"),
])
def test_bad_csv_records_are_refused_naming_the_row(tmp_path, installation, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(CaseError) as err:
        read_stream(path, installation)
    assert err.value.field == "measurements" and message in err.value.message
    with pytest.raises(CaseError) as err:  # the same when read in windows
        list(iter_windows(path, 1.0, 0.0, installation))
    assert message in err.value.message


def test_a_channel_the_installation_lacks_is_refused(tmp_path, installation):
    path = tmp_path / "r.csv"
    path.write_text("time [s],G9.strain\n0,1\n0.002,1\n0.004,1\n")
    with pytest.raises(CaseError, match="channel 'G9.strain': the installation has no station 'G9'"):
        read_stream(path, installation)
    assert read_stream(path).n_samples == 3  # without an installation, any station


def test_bad_hdf5_records_are_refused(tmp_path, installation):
    rec = synthetic(n=500)
    path = write_stream_h5(rec, tmp_path / "r.h5")
    with h5py.File(path, "r+") as f:
        f["samples"][123, 4] = np.nan
    with pytest.raises(CaseError, match=r"sample 123 \(t = 0.246 s\) of channel 'G5.strain': values must be finite"):
        read_stream(path, installation)
    path = write_stream_h5(rec, tmp_path / "r2.h5")
    with h5py.File(path, "r+") as f:
        hits = f["hits"][()]
        hits["lane"][7] = 3
        del f["hits"]
        f["hits"] = hits
    with pytest.raises(CaseError, match=r"hits\[7\]: lane 3 does not exist"):
        read_stream(path, installation)
    with h5py.File(path, "r+") as f:
        hits["lane"][7] = 0
        hits["t_s"][[5, 6]] = hits["t_s"][[6, 5]]
        del f["hits"]
        f["hits"] = hits
    with pytest.raises(CaseError, match=r"hits\[6\]: .* hits must be in time order"):
        read_stream(path, installation)
    with h5py.File(path, "r+") as f:
        f.attrs["format"] = "something else"
    with pytest.raises(CaseError, match="attribute format"):
        read_stream(path)


def test_writing_is_atomic(tmp_path):
    rec = synthetic(n=100)
    path = write_stream(rec, tmp_path / "r.h5")
    before = path.read_bytes()
    bad = StreamRecord(t0_s=0.0, dt_s=0.002, channels={"G1.oops": np.zeros(100)})
    with pytest.raises(KeyError):
        write_stream(bad, path)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["r.h5"]


def test_identify_reader_keeps_labelled_hits_and_refuses_unlabelled_ones():
    text = "# hit,0,1,-7.0,0.72\n# hit,0,0,-7.0,0.30\ntime [s],S5.deflection [m]\n0,1\n0.1,2\n0.2,3\n"
    rec = read_records(io.StringIO(text))
    assert rec.hits[0].times_s.tolist() == [[0.30, 0.72]]
    with pytest.raises(CaseError, match="row 1: '# hit,LANE,X_M,TIME_S' is an unlabelled hit"):
        read_records(io.StringIO("# hit,0,-7.0,0.3\ntime [s],S5.deflection [m]\n0,1\n0.1,2\n0.2,3\n"))
