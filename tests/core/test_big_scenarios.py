"""Big scenarios load in bounded memory (issue 17, item 3): a long list of indices is read
straight into an int64 array, not through millions of Python ints, and means exactly what
msgspec would have read; anything that is not a plain list of integers is left to msgspec,
which names what is wrong."""

from __future__ import annotations

import json
import tracemalloc

import msgspec
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfc_core.scenario import (
    BIG_LIST,
    ScenarioError,
    _plain_ints,
    load_scenario,
    parse_scenario,
)


def _big_doc(n: int, seed: int = 0, n_cells: int = 1 << 20) -> tuple[bytes, np.ndarray]:
    idx = np.random.default_rng(seed).integers(1, n_cells, n)
    body = ",".join(map(str, idx.tolist()))
    return (b'{"name": "big", "iteration": 10, "obstacles": {"indices": [' + body.encode()
            + b"]}}"), idx


def test_a_big_list_of_indices_loads_in_under_4x_its_size(tmp_path) -> None:
    doc, idx = _big_doc(1_500_000)
    path = tmp_path / "big.json"
    path.write_bytes(doc)
    del idx
    tracemalloc.start()
    try:
        sc = load_scenario(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 4 * len(doc), f"peak {peak / len(doc):.1f}x the file"
    assert isinstance(sc.obstacles.indices, np.ndarray)


def test_the_lifted_list_means_what_msgspec_reads(tmp_path) -> None:
    doc, idx = _big_doc(30_000, seed=1, n_cells=64 * 64)
    doc = doc.replace(b'"iteration": 10', b'"iteration": 6')
    sc = parse_scenario(doc)
    want = np.zeros(4096, bool)
    want[idx] = True
    assert (sc.blocked_mask() == want).all()
    back = json.loads(sc.to_json())  # it writes back as a plain list
    assert back["obstacles"]["indices"] == idx.tolist()


def test_a_bad_index_in_a_big_list_is_named_as_before() -> None:
    idx = np.random.default_rng(2).integers(1, 4096, 30_000).astype(str)
    head = b'{"name": "big", "iteration": 6, "obstacles": {"indices": ['
    i = 12_345  # that index becomes 9999, and then a float: both named by field and place
    for value, message in (("9999", rf"^obstacles\.indices\[{i}\]: 9999 is outside 0\.\.4095"),
                           ("2.5", rf"^obstacles\.indices\[{i}\]: expected int, got float")):
        parts = idx.tolist()
        parts[i] = value
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(head + ",".join(parts).encode() + b"]}}")


def test_big_lists_in_regions_are_lifted_too() -> None:
    idx = np.arange(1, 30_000) % 4095 + 1
    region = {"rect": [0, 0, 1, 1], "iteration": 6, "obstacles": {"indices": idx.tolist()}}
    sc = parse_scenario(json.dumps({"name": "m", "regions": [region]}))
    assert isinstance(sc.spec.regions[0].obstacles.indices, np.ndarray)
    assert sc.blocked_mask().sum() == len(set(idx.tolist()))


_elements = st.one_of(st.integers(-10**19, 10**19).map(str),
                      st.sampled_from(["", "-", "01", "1.5", "1e3", "- 1", "--2", "0", "-0",
                                       "1 2", "x", "00"]))


@settings(max_examples=400, deadline=None)
@given(st.lists(_elements, min_size=1, max_size=12), st.sampled_from([",", " , ", ",\n"]))
def test_plain_ints_agrees_with_msgspec_wherever_it_answers(parts, sep) -> None:
    body = sep.join(parts).encode()
    got = _plain_ints(body)
    try:
        want = msgspec.json.decode(b"[" + body + b"]", type=list[int])
    except (msgspec.DecodeError, msgspec.ValidationError):
        want = None
    if got is not None:  # when it answers, msgspec reads the very same numbers
        assert want is not None and got.tolist() == want
    elif want and all(abs(v) < 10**18 for v in want):  # [] is msgspec's, it costs nothing
        pytest.fail(f"declined a plain list: {body!r}")


def test_small_files_take_the_ordinary_path() -> None:
    assert BIG_LIST >= 1 << 12
    sc = parse_scenario(b'{"iteration": 3, "obstacles": {"indices": [5, 6]}}')
    assert isinstance(sc.obstacles.indices, list)


def test_a_mosaic_too_big_is_refused_from_its_numbers() -> None:
    regions = [{"rect": [i / 8, j / 8, (i + 1) / 8, (j + 1) / 8], "iteration": 10}
               for i in range(8) for j in range(8)]  # 64 x 1M cells: never built
    with pytest.raises(ScenarioError, match=r"^regions: 67,108,864 cells in all, over the "
                                            r"limit of 4,194,304"):
        parse_scenario(json.dumps({"regions": regions}))
    many = [{"rect": [0, 0, 1, 1], "iteration": 1}] * 5000
    with pytest.raises(ScenarioError, match=r"^regions: 5,000 regions, over the limit"):
        parse_scenario(json.dumps({"regions": many}))
