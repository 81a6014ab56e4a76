"""The paper's Table 2, reproduced: its conclusions hold, and the best method meets its targets."""
import json

import pytest

from app.cli import main
from core.studies.table2 import table2, write_outputs
from app.schemas import CaseSchema
from core import presets


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    result = table2()
    out = tmp_path_factory.mktemp("table2")
    write_outputs(result, out)
    return result, out


def row(result, name, response="deflection", axle=0):
    (r,) = [r for r in result["rows"] if r["id"] == name and r["response"] == response and r["axle"] == axle]
    return r


def test_every_preset_is_a_valid_case():
    assert presets.names()[:2] == ["baseline", "inertia-no"]
    for name in presets.names():
        CaseSchema.model_validate(presets.preset(name))


def test_outputs_are_written(table):
    result, out = table
    data = json.loads((out / "table2.json").read_text())
    assert {"rows", "runtime_s", "seeds"} <= set(data)
    keys = {"id", "response", "axle", "error_percent", "paper_percent", "best_error_percent", "best_method"}
    assert all(keys <= set(r) for r in data["rows"])
    ids = {(r["id"], r["response"]) for r in data["rows"]}
    assert {(n, resp) for n in presets.names() for resp in ("deflection", "strain")} <= ids
    assert (out / "table2.csv").read_text().startswith("id,response,axle")
    assert "| baseline |" in (out / "table2.md").read_text()
    figures = json.loads((out / "figures.json").read_text())
    assert {"road_profile", "decomposition_S5_deflection", "influence_surface_S5_deflection"} <= set(figures["_common"])


def test_conclusion_ignoring_inertia_gives_large_errors(table):
    result, _ = table
    base, none = row(result, "baseline"), row(result, "inertia-no")
    assert none["error_percent"] >= 15.0
    assert none["error_percent"] >= 10.0 * base["error_percent"]


def test_conclusion_speed_and_route_hardly_matter(table):
    result, _ = table
    base = row(result, "baseline")["error_percent"]
    for name in ("speed-5", "speed-20", "route-R1", "route-R3"):
        assert abs(row(result, name)["error_percent"] - base) <= 1.5, name


def test_conclusion_error_grows_with_noise(table):
    result, _ = table
    for key in ("error_percent", "best_error_percent"):
        values = [row(result, n)[key] for n in ("baseline", "noise-5", "noise-10")]
        assert values == sorted(values) and values[0] < values[2], key


def test_conclusion_two_vehicles_are_harder_than_one(table):
    result, _ = table
    for key in ("error_percent", "best_error_percent"):
        one = row(result, "baseline")[key]
        for name in ("two-vehicles-same-lane", "two-vehicles-two-lanes"):
            mean = (row(result, name, axle=0)[key] + row(result, name, axle=1)[key]) / 2
            assert mean > one, (name, key)


def test_best_method_accuracy_targets(table):
    result, _ = table
    assert row(result, "baseline")["best_error_percent"] <= 0.5
    assert row(result, "baseline", "strain")["best_error_percent"] <= 2.0
    assert row(result, "noise-10")["best_error_percent"] <= 2.5
    for name in ("two-vehicles-same-lane", "two-vehicles-two-lanes"):
        for axle in (0, 1):
            assert row(result, name, axle=axle)["best_error_percent"] <= 3.0
    full = row(result, "baseline")["best_error_percent"]
    assert row(result, "baseline-sensors")["best_error_percent"] <= full + 1.0


def test_presets_cli(capsys):
    assert main(["presets"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in presets.names())
    assert main(["presets", "show", "noise-10"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["identification"]["noise"]["level"] == 0.10
    assert main(["presets", "show", "nope"]) == 2


def test_forked_workers_give_the_same_numbers(table):
    """Sharing the simulations among worker processes changes nothing but the time taken."""
    serial, _ = table
    seeds = tuple(serial["seeds"])
    parallel = table2(seeds=seeds, workers=2)
    assert parallel["rows"] == serial["rows"]  # exactly, every float
    assert json.dumps(parallel["figures"]) == json.dumps(serial["figures"])


def test_reproduce_refuses_zero_workers(tmp_path, capsys):
    assert main(["reproduce", "table2", "-o", str(tmp_path / "out"), "--workers", "0"]) == 2
    assert "error: --workers: must be at least 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("idle_share, cpus, expected", [
    (0.5, 2, 2),    # the other core idle while this process kept one busy: one worker more
    (0.3, 2, 2),    # the other core more than half idle
    (0.1, 2, 1),    # neighbours on the other core: no worker without a core
    (0.0, 2, 1),
    (0.9, 8, 4),    # capped
    (1.0, 1, 1),
])
def test_auto_workers_follow_the_idle_cores(monkeypatch, idle_share, cpus, expected):
    from core import table2 as t2

    monkeypatch.setattr(t2.os, "cpu_count", lambda: cpus)
    before, after = (1000, 5000), (1000 + int(idle_share * 800), 5800)
    assert t2._idle_workers(before, after, cpus=cpus) == expected
    assert t2._idle_workers(None, after, cpus=cpus) == 1  # nothing to tell: this process alone


def test_table2_refuses_bad_workers():
    for bad in (0, -1, 1.5, "many", True):
        with pytest.raises(ValueError, match="workers: must be a positive integer or 'auto'"):
            table2(seeds=(1,), workers=bad)


def test_reproduce_refuses_workers_that_are_not_a_number(tmp_path, capsys):
    assert main(["reproduce", "table2", "-o", str(tmp_path / "out"), "--workers", "many"]) == 2
    assert "error: --workers: must be an integer or 'auto', got 'many'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
