"""Fuzz: random mutations of every static scenario, through the CLI's loader in process
(``load_scenario`` on a file, then ``with_overrides`` as ``sfc-viewer run`` does).  Whatever
the bytes, the only exception that may escape is the documented ``ScenarioError``, and no
numpy warning may be printed (warnings are errors here).

Every static scenario x 2 kinds x ``EXAMPLES`` examples (``WANTED``; 7,200 with 18 scenarios).
Each test reports the examples it ran (``helpers.claim``), and tests/test_readme_claims.py
holds the figure in docs/security.md to their sum."""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path

import pytest
from helpers import ROOT, claim
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfc_core.scenario import ScenarioError, load_scenario, with_overrides

STATIC = sorted((ROOT / "static_scenarios").glob("*.json"))
EXAMPLES = 200
WANTED = len(STATIC) * 2 * EXAMPLES
WORK = Path(tempfile.mkdtemp(prefix="sfc-fuzz-"))


@pytest.fixture(scope="module", autouse=True)
def _work_folder():
    """A folder whose maps/ is the static one, so a relative map path resolves as it does
    beside the originals."""
    (WORK / "maps").symlink_to(ROOT / "static_scenarios" / "maps")
    yield
    for p in WORK.iterdir():
        p.unlink()
    WORK.rmdir()


CASES = []


def load_like_the_cli(data: bytes, overrides: dict) -> None:
    CASES.append(1)
    path = WORK / "fuzzed.json"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning line is off-contract too
        try:
            scenario = load_scenario(path)
            with_overrides(scenario, **overrides)
        except ScenarioError as e:
            assert str(e) and "\n" not in str(e), repr(str(e))  # one line, never empty


overrides = st.fixed_dictionaries({}, optional={
    "iteration": st.integers(-3, 12), "start": st.integers(-2, 5000),
    "curve": st.sampled_from(["hilbert", "peano", "moore", "zorder"])})

# --------------------------------------------------------------------------- bytes


@st.composite
def byte_mutation(draw, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate", "bom", "dup"]))
        i = draw(st.integers(0, max(len(buf) - 1, 0)))
        if op == "flip" and buf:
            buf[i] = draw(st.integers(0, 255))
        elif op == "insert":
            buf[i:i] = draw(st.sampled_from([b"\x00", b"\xff", b"\xef\xbb\xbf", b"[", b"}",
                                             b",", b'"', b"-", b"1e999", b"\\u0000", b"9" * 30,
                                             b"NaN", b"\xc3", b"\n"]))
        elif op == "delete":
            del buf[i:i + draw(st.integers(1, 8))]
        elif op == "truncate":
            del buf[i:]
        elif op == "bom":
            buf[0:0] = b"\xef\xbb\xbf"
        elif op == "dup":
            j = draw(st.integers(i, min(len(buf), i + 40)))
            buf[j:j] = buf[i:j]
    return bytes(buf)


@pytest.mark.parametrize("source", STATIC, ids=[p.stem for p in STATIC])
def test_byte_mutations_raise_only_scenario_error(source):
    data = source.read_bytes()

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(byte_mutation(data), overrides)
    def check(mutated, over):
        load_like_the_cli(mutated, over)

    before = len(CASES)
    check()
    claim(len(CASES) - before)


# --------------------------------------------------------------------------- structure

VALUES = st.one_of(
    st.integers(-(2**70), 2**70), st.sampled_from([0, 1, -1, 3, 10, 11, 2**31, 2**63, 2**64]),
    st.floats(allow_nan=False), st.sampled_from([0.5, 1e308, -1e308, 1e-320, 0.0, -0.0]),
    st.booleans(), st.none(), st.text(max_size=8),
    st.sampled_from(["hilbert", "peano", "rect", "circle", "polygon", "../maps/x.map",
                     "/dev/zero", "/etc/passwd", "a\x00b", "maps", "/proc/self/environ"]),
    st.lists(st.integers(-5, 70000), max_size=6),
    st.lists(st.lists(st.integers(-2, 40), min_size=2, max_size=3), max_size=4),
    st.lists(st.floats(-2, 2, allow_nan=False), min_size=0, max_size=5),
    st.lists(st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=2, max_size=2),
             max_size=6),
    st.dictionaries(st.sampled_from(["type", "rect", "center", "radius", "points", "count",
                                     "fraction", "seed", "clustering", "x"]),
                    st.integers(-3, 3) | st.floats(-2, 2), max_size=3),
)


def _paths(value, path=()):
    yield path
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value[:8]):
            yield from _paths(v, path + (i,))


@st.composite
def json_mutation(draw, doc):
    doc = json.loads(json.dumps(doc))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        if not path:
            continue
        *parent_path, key = path
        parent = doc
        for p in parent_path:
            parent = parent[p]
        op = draw(st.sampled_from(["set", "set", "delete", "add"]))
        if op == "set":
            parent[key] = draw(VALUES)
        elif op == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["indices", "cells", "shapes", "random", "map",
                                         "regions", "extra", "iteration", "start"]))] = \
                draw(VALUES)
        else:
            parent.append(draw(VALUES))
    return json.dumps(doc, allow_nan=True).encode()


@pytest.mark.parametrize("source", STATIC, ids=[p.stem for p in STATIC])
def test_structural_mutations_raise_only_scenario_error(source):
    doc = json.loads(source.read_bytes())

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(json_mutation(doc), overrides)
    def check(mutated, over):
        load_like_the_cli(mutated, over)

    before = len(CASES)
    check()
    claim(len(CASES) - before)


def test_zz_the_fuzz_ran_its_cases(request):
    """Last in the file: when the whole file runs, hypothesis really ran every case."""
    selected = [i for i in request.session.items if i.module is request.module]
    if len(selected) < 2 * len(STATIC) + 1:
        pytest.skip("only part of the fuzz was selected")
    assert len(CASES) == WANTED
