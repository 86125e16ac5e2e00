"""A scenario's ``expect`` (issue 30): every kind of bound holds or fails against the run it
names, every override changes the run that is checked, and every bad bound is refused with
ONE line that names its key."""

from __future__ import annotations

import json

import pytest
from helpers import STATIC

from sfc_core.case import evaluate, measure
from sfc_core.expect import KINDS, expect_from_values, holds
from sfc_core.run import run_scenario
from sfc_core.scenario import ScenarioError, parse_scenario, with_overrides

EXAMPLE1 = json.loads((STATIC / "example1.json").read_text())
BARE = {k: v for k, v in EXAMPLE1.items() if k != "expect"}
# Example 1 as this project runs it (and the paper walks it through): 56 moves, 51 cells.
MOVES, REACHABLE, DETECTED, UNDETECTED, REVISITS = 56, 51, 9, 4, 6


def case(expect: dict, **extra) -> object:
    return parse_scenario(json.dumps({**BARE, **extra, "expect": expect}).encode(), STATIC)


def outcome(expect: dict, **extra) -> dict[str, tuple[object, bool]]:
    return {o.key: (o.value, o.passed) for o in evaluate(case(expect, **extra)).outcomes}


def error_of(expect: object, **extra) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(json.dumps({**BARE, **extra, "expect": expect}).encode(), STATIC)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    return message


# --------------------------------------------------------------------------- each kind of bound


def test_max_holds_at_the_value_and_fails_one_below() -> None:
    assert outcome({"moves": {"max": MOVES}}) == {"moves": (MOVES, True)}
    assert outcome({"moves": {"max": MOVES - 1}}) == {"moves": (MOVES, False)}
    assert outcome({"revisits": {"max": REVISITS - 1}})["revisits"] == (REVISITS, False)
    assert outcome({"makespan": {"max": MOVES}})["makespan"] == (MOVES, True)  # one agent


def test_min_holds_at_the_value_and_fails_just_above() -> None:
    assert outcome({"coverage": {"min": 100}}) == {"coverage": (100.0, True)}
    assert outcome({"coverage": {"min": 99.5}})["coverage"][1]
    # arc's path keeps half a cell from every blocked cell: 0.6 is more than it has
    assert outcome({"min_clearance_truth": {"min": 0.6}})["min_clearance_truth"][1] is False
    assert outcome({"min_clearance_truth": {"min": 0.5}})["min_clearance_truth"][1] is True


def test_equals_holds_only_at_the_value() -> None:
    assert outcome({"detected": {"equals": DETECTED}}) == {"detected": (DETECTED, True)}
    assert outcome({"detected": {"equals": DETECTED + 1}}) == {"detected": (DETECTED, False)}
    assert outcome({"reachable": {"equals": REACHABLE}})["reachable"] == (REACHABLE, True)
    assert outcome({"reachable": {"equals": REACHABLE - 1}})["reachable"][1] is False


def test_between_includes_both_ends() -> None:
    for lo, hi, ok in [(UNDETECTED, UNDETECTED, True), (0, UNDETECTED, True),
                       (UNDETECTED, 99, True), (0, UNDETECTED - 1, False),
                       (UNDETECTED + 1, 99, False)]:
        assert outcome({"undetected": {"between": [lo, hi]}})["undetected"] == (UNDETECTED, ok)


def test_finished_is_a_boolean() -> None:
    assert outcome({"finished": True}) == {"finished": (True, True)}
    assert outcome({"finished": False}) == {"finished": (True, False)}


def test_never_free_when_sensed_on_a_changing_map() -> None:
    door = json.loads((STATIC / "door.json").read_text())
    door.pop("expect", None)
    sc = parse_scenario(json.dumps({**door, "expect": {"never_free_when_sensed": {"max": 0},
                                                       "makespan": {"max": 1}}}), STATIC)
    got = {o.key: (o.value, o.passed) for o in evaluate(sc).outcomes}
    assert got["never_free_when_sensed"] == (0, True)
    team = run_scenario(with_overrides(parse_scenario(json.dumps(door), STATIC)))
    assert got["makespan"] == (team.metrics.makespan, False)  # waits counted, not moves
    assert team.metrics.makespan > team.metrics.moves


def test_trajectory_keys_follow_the_method() -> None:
    arc = outcome({"max_curvature": {"max": 2.0}})["max_curvature"]
    assert arc == (pytest.approx(2.0), True)  # arc's r = d/2: curvature 1/r
    spline = evaluate(case({"max_curvature": {"max": 2.0}, "trajectory": "spline"}))
    assert spline.run["trajectory"] == "spline"
    assert spline.outcomes[0].value != pytest.approx(2.0)


def test_a_float_bound_tolerates_rounding_only() -> None:
    assert holds(_b(min=100), 100 * 51 / 51)
    assert holds(_b(min=0.5), 0.4999999999999994)
    assert not holds(_b(min=0.5), 0.4999)
    assert not holds(_b(max=56), 56.001)


def _b(**kw):
    from sfc_core.expect import Bound

    return Bound(**kw)


def test_every_bound_fails_on_the_opposite_of_the_truth() -> None:
    """One run, every key, each bound just past the value: all fail (so none is vacuous)."""
    sc = case({"moves": {"max": 1}})
    values, _ = measure(sc)
    bad = {"coverage": {"min": 100}, "moves": {"max": values["moves"] - 1},
           "revisits": {"max": values["revisits"] - 1},
           "makespan": {"max": values["makespan"] - 1},
           "detected": {"between": [values["detected"] + 1, values["detected"] + 5]},
           "undetected": {"equals": values["undetected"] + 1}, "finished": False,
           "reachable": {"equals": values["reachable"] + 1},
           "max_curvature": {"max": values["max_curvature"] / 2},
           "min_clearance_truth": {"min": values["min_clearance_truth"] + 0.1}}
    got = outcome(bad)
    assert set(got) == set(bad)
    assert [k for k, (_, ok) in got.items() if ok] == ["coverage"]  # 100 % is the truth


# --------------------------------------------------------------------------- overrides


def test_strategy_override_runs_that_strategy() -> None:
    paper = run_scenario(case({"moves": {"max": 1}}), strategy="paper").metrics.moves
    for strategy in ("nearest", "ba-star"):
        sc = case({"moves": {"max": 10_000}, "strategy": strategy})
        r = evaluate(sc)
        assert r.run["strategy"] == strategy
        assert r.outcomes[0].value == run_scenario(sc, strategy=strategy).metrics.moves
    r = evaluate(case({"moves": {"max": paper}, "strategy": "paper"}))
    assert r.passed and r.outcomes[0].value == paper
    ba = evaluate(case({"moves": {"max": paper}, "strategy": "ba-star"}))
    assert not ba.passed and ba.outcomes[0].value > paper  # BA*'s 69 moves against 56


def test_agents_override_runs_a_team() -> None:
    r = evaluate(case({"makespan": {"max": MOVES - 1}, "moves": {"max": 10_000},
                       "agents": 2}))
    got = {o.key: o.value for o in r.outcomes}
    team = run_scenario(with_overrides(case({"moves": {"max": 1}}), agents=2)).metrics
    assert r.run["agents"] == 2
    assert got["makespan"] == team.makespan < MOVES  # two agents finish sooner
    assert got["moves"] == team.moves and r.passed


def test_curve_override_runs_that_curve() -> None:
    r = evaluate(case({"moves": {"max": MOVES}, "curve": "moore"}))
    moore = run_scenario(with_overrides(case({"moves": {"max": 1}}), curve="moore")).metrics
    assert r.run["curve"] == "moore" and r.outcomes[0].value == moore.moves != MOVES


def test_overrides_leave_the_scenario_itself_alone() -> None:
    sc = case({"moves": {"max": 1}, "curve": "moore", "agents": 2})
    assert sc.curve == "hilbert" and sc.agents == 1
    assert run_scenario(sc).metrics.moves == MOVES


# --------------------------------------------------------------------------- bad bounds


@pytest.mark.parametrize("key", [k for k in KINDS if k != "finished"])
def test_a_bad_bound_names_its_key(key: str) -> None:
    allowed = KINDS[key]
    wrong = next(k for k in ("max", "min", "equals") if k not in allowed)
    message = error_of({key: {wrong: 1}})
    assert message.startswith(f"expect.{key}: takes "), message
    assert error_of({key: {allowed[0]: "many"} if allowed[0] != "between"
                     else {"between": "many"}}).startswith(f"expect.{key}.{allowed[0]}: ")
    assert error_of({key: {}}).startswith(f"expect.{key}: give one bound")
    assert error_of({key: {"maximum": 3}}).startswith(f"expect.{key}: unknown field")
    assert error_of({key: 80}).startswith(f"expect.{key}: expected")
    negative = {allowed[0]: -1} if allowed[0] != "between" else {"between": [-1, 2]}
    assert error_of({key: negative}).startswith(f"expect.{key}.{allowed[0]}"), key


def test_a_bad_finished_names_its_key() -> None:
    assert error_of({"finished": "yes"}).startswith("expect.finished: expected bool")
    assert error_of({"finished": {"equals": True}}).startswith("expect.finished: expected")


def test_bad_bounds_of_each_kind() -> None:
    assert error_of({"detected": {"between": [5, 3]}}).startswith(
        "expect.detected.between: [5, 3] runs the wrong way")
    assert error_of({"detected": {"equals": 5.5}}).startswith(
        "expect.detected.equals: 5.5 must be a whole number")
    assert error_of({"detected": {"between": [1]}}).startswith("expect.detected.between: ")
    assert error_of({"coverage": {"min": 120}}).startswith("expect.coverage.min: 120 is over")
    assert error_of({"moves": {"max": 5, "min": 3}}).startswith(
        "expect.moves: one bound only, not max and min")
    assert error_of({"movs": {"max": 5}}) == "expect: unknown field 'movs'"
    assert error_of({}).startswith("expect: give at least one bound")
    assert error_of([1]).startswith("expect: expected")


def test_bad_overrides_name_their_key() -> None:
    ok = {"moves": {"max": 80}}
    assert error_of({**ok, "strategy": "fastest"}).startswith("expect.strategy: 'fastest'")
    assert error_of({**ok, "curve": "sierpinski"}).startswith("expect.curve: 'sierpinski'")
    assert error_of({**ok, "curve": "hilbert3d"}).startswith("expect.curve: 'hilbert3d' is 3D")
    assert error_of({**ok, "agents": 0}).startswith("expect.agents: 0 must be within")
    assert error_of({**ok, "agents": 60}).startswith(
        "expect.agents: the run it asks for does not fit")  # 51 free cells
    assert error_of({**ok, "agents": 2, "strategy": "nearest"}).startswith(
        "expect.strategy: several agents run the paper's rule only")
    assert error_of({**ok, "trajectory": "arc"}).startswith("expect.trajectory: names")
    assert error_of({"max_curvature": {"max": 2}, "trajectory": "bezier"}).startswith(
        "expect.trajectory: 'bezier'")
    three = json.loads((STATIC / "warehouse_3d.json").read_text())
    three.pop("expect")
    with pytest.raises(ScenarioError, match=r"^expect\.max_curvature: a trajectory"):
        parse_scenario(json.dumps({**three, "expect": {"max_curvature": {"max": 2}}}), STATIC)


# --------------------------------------------------------------------------- the file


def test_expect_round_trips_and_is_left_out_when_unset() -> None:
    sc = case({"moves": {"max": 56}, "detected": {"between": [1, 9]}, "finished": True,
               "agents": 2})
    again = json.loads(sc.to_json())
    assert again["expect"] == {"agents": 2, "moves": {"max": 56},
                               "detected": {"between": [1, 9]}, "finished": True}
    assert "expect" not in parse_scenario(json.dumps(BARE)).to_dict()


def test_expect_from_values_is_met_by_its_run_and_by_no_worse_one() -> None:
    sc = case({"moves": {"max": 1}})
    values, _ = measure(sc)
    exact = expect_from_values(values)
    assert exact["moves"] == {"max": MOVES} and exact["detected"] == {"equals": DETECTED}
    assert evaluate(case(exact)).passed
    loose = expect_from_values(values, 0.1)
    assert loose["moves"] == {"max": 62} and loose["detected"] == {"between": [8, 10]}
    assert loose["reachable"] == {"equals": REACHABLE} and loose["coverage"] == {"min": 90.0}
    assert evaluate(case(loose)).passed
    with pytest.raises(ValueError, match="^margin: "):
        expect_from_values(values, -0.1)


def test_a_run_with_other_settings_is_not_held_to_the_files_expect() -> None:
    """``run --curve hilbert3d`` on Example 1, whose expect bounds its 2D trajectory, runs:
    the overridden scenario drops the expect (it is about the file's own run)."""
    sc = case({"max_curvature": {"max": 2.0}, "moves": {"max": 56}})
    three = with_overrides(sc, curve="hilbert3d")
    assert three.curve == "hilbert3d" and three.spec.expect is None
    assert with_overrides(sc, agents=2).spec.expect is None
    assert with_overrides(sc).spec.expect is sc.spec.expect  # nothing changed: the same file
