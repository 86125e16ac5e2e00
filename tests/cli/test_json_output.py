"""``run --json`` written by msgspec straight from the arrays (``sfc_core.jsonout``) parses
to the very document the standard ``json`` module gave before, on every kind of run; and
``--json-compact`` and ``--fields`` select from that document."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, run_cli
from sfc_core.jsonout import RAW_FROM, Gather, Scratch, encode, int_array_json, write_json
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario, with_overrides

SCENARIOS = ROOT / "static_scenarios"


@pytest.fixture(scope="module")
def big_map(tmp_path_factory) -> Path:
    """Big enough that every list of the document goes through the compiled printer."""
    path = tmp_path_factory.mktemp("json") / "big.json"
    path.write_text(json.dumps({"name": "big", "curve": "hilbert", "iteration": 7,
                                "obstacles": {"random": {"fraction": 0.3, "seed": 1}}}))
    return path


def _result(scenario_path: Path, *extra: str):
    sc = load_scenario(scenario_path)
    opts = dict(zip(extra[::2], extra[1::2]))
    if "--iteration" in opts:
        sc = with_overrides(sc, iteration=int(opts["--iteration"]))
    if "--agents" in opts:
        sc = with_overrides(sc, agents=int(opts["--agents"]))
    return run_scenario(sc, strategy=opts.get("--strategy", "paper"),
                        crossing=opts.get("--crossing", "unified"))


def _old(result) -> dict:
    """What ``run --json`` printed before: the document's lists through ``json.dumps``."""
    return json.loads(json.dumps(result.to_json_dict(), separators=(",", ":")))


def _new(result, compact: bool = False) -> dict:
    out = io.BytesIO()
    write_json(result.to_json_dict(arrays=True, compact=compact), out)
    return json.loads(out.getvalue())


def _timeless(doc: dict) -> dict:
    """The document but the planner's wall time, which no two runs share."""
    return {**doc, "metrics": {k: v for k, v in doc["metrics"].items() if k != "seconds"}}


CASES = [
    ("static", SCENARIOS / "example1.json", ()),
    ("static, nearest", SCENARIOS / "tight_space.json", ("--strategy", "nearest")),
    ("agents", SCENARIOS / "example1.json", ("--agents", "3")),
    ("dynamic", SCENARIOS / "crossing_movers.json", ()),
    ("dynamic, door", SCENARIOS / "door.json", ()),
    ("mosaic", SCENARIOS / "nonuniform_mosaic.json", ()),
    ("mosaic, handover", SCENARIOS / "nonuniform_mosaic.json", ("--crossing", "handover")),
    ("3d", SCENARIOS / "warehouse_3d.json", ()),
]


@pytest.mark.parametrize("label,path,extra", CASES, ids=[c[0] for c in CASES])
def test_the_new_json_parses_to_the_old_document(label, path, extra) -> None:
    result = _result(path, *extra)
    assert _new(result) == _old(result)  # exactly, floats included
    ran = run_cli("run", str(path), "--json", *extra)  # and the command prints it
    assert ran.returncode == 0, ran.stderr
    assert _timeless(json.loads(ran.stdout)) == _timeless(_old(result))


@pytest.mark.parametrize("extra", [(), ("--agents", "4"), ("--strategy", "ba-star")],
                         ids=["one agent", "agents", "ba-star"])
def test_a_big_run_parses_to_the_old_document(big_map, extra) -> None:
    result = _result(big_map, *extra)
    new = _new(result)
    assert len(new["path"]) > RAW_FROM and len(new["cells"]) > RAW_FROM
    assert new == _old(result)


def test_a_big_3d_run_parses_to_the_old_document(tmp_path) -> None:
    path = tmp_path / "cube.json"
    path.write_text(json.dumps({"curve": "hilbert3d", "iteration": 5,
                                "obstacles": {"random": {"fraction": 0.2, "seed": 4}}}))
    result = _result(path)
    new = _new(result)
    assert new["dim"] == 3 and len(new["cells_of_path"]) > RAW_FROM
    assert new == _old(result)


def test_compact_leaves_out_only_the_derivable_cells(big_map) -> None:
    result = _result(big_map)
    full = _new(result)
    assert "cells" in full
    assert _new(result, compact=True) == {k: v for k, v in full.items() if k != "cells"}
    team = _result(big_map, "--agents", "2")
    assert _new(team, compact=True) == {k: v for k, v in _new(team).items() if k != "cells"}
    mosaic = _result(SCENARIOS / "nonuniform_mosaic.json")  # no curve gives its cells: kept
    assert _new(mosaic, compact=True) == _new(mosaic)
    ran = run_cli("run", str(big_map), "--json-compact")  # implies --json
    assert ran.returncode == 0, ran.stderr
    assert _timeless(json.loads(ran.stdout)) == _timeless(_new(result, compact=True))


def test_fields_selects_keys_in_order(big_map) -> None:
    full = _new(_result(big_map))
    ran = run_cli("run", str(big_map), "--fields", "metrics,path")  # implies --json
    assert ran.returncode == 0, ran.stderr
    got = json.loads(ran.stdout)
    assert list(got) == ["metrics", "path"]
    assert _timeless(got) == {"metrics": _timeless(full)["metrics"], "path": full["path"]}
    team = json.loads(run_cli("run", str(big_map), "--agents", "2", "--fields",
                              "agents").stdout)
    assert len(team["agents"]) == 2


@pytest.mark.parametrize("fields,message", [
    ("path,nope", "--fields: 'nope' is not in this run's document; its keys: name, curve"),
    ("path,,metrics", "--fields: 'path,,metrics' must be distinct key names"),
    ("path,path", "must be distinct key names"),
])
def test_bad_fields_name_the_option(fields, message) -> None:
    ran = run_cli("run", str(SCENARIOS / "example1.json"), "--fields", fields)
    assert ran.returncode == 2 and ran.stdout == ""
    assert message in ran.stderr and "Traceback" not in ran.stderr


def test_the_printer_prints_what_tolist_gives() -> None:
    rng = np.random.default_rng(0)
    for a in [np.arange(-5, 5), np.zeros(0, np.int64), np.array([[1, -2], [30, 4]], np.int32),
              np.zeros((0, 2), np.int64), np.array([[7]]), np.array([0], np.uint8),
              np.array([np.iinfo(np.int64).min + 1, np.iinfo(np.int64).max]),
              np.arange(12, dtype=np.int8).reshape(4, 3),
              rng.integers(-10**9, 10**9, size=(5000, 3)),
              rng.integers(-1, 3, size=RAW_FROM + 1).astype(np.int16)[::2]]:
        text = bytes(int_array_json(a))
        assert json.loads(text) == a.tolist()
        assert json.loads(encode({"a": a, "s": a.sum() if a.size else np.int32(1)})) == {
            "a": a.tolist(), "s": (a.sum() if a.size else np.int32(1)).item()}
    with pytest.raises(TypeError):
        int_array_json(np.zeros(3))


def test_a_gather_prints_the_rows_it_names() -> None:
    table = np.random.default_rng(1).integers(-50, 5000, size=(300, 2)).astype(np.int32)
    index = np.random.default_rng(2).integers(0, 300, size=RAW_FROM * 2).astype(np.int32)
    rows = Gather(table, index)
    assert json.loads(bytes(int_array_json(rows))) == table[index].tolist()
    assert json.loads(bytes(int_array_json(Gather(table[:, 0], index)))) == \
        table[index, 0].tolist()
    scratch = Scratch()
    out = io.BytesIO()
    write_json({"a": rows, "b": np.arange(RAW_FROM * 3), "c": rows}, out, scratch)
    assert json.loads(out.getvalue()) == {"a": table[index].tolist(),
                                          "b": list(range(RAW_FROM * 3)),
                                          "c": table[index].tolist()}
    with pytest.raises(IndexError):
        int_array_json(Gather(table, np.array([0, 300])))
