"""CorrespondenceOptions (dep_core/correspondence/options.py): what it accepts, what it refuses
and with which words, and its provenance dict."""
from __future__ import annotations

import dataclasses
import json

import pytest

from dep_core.core.errors import ParameterError
from dep_core.correspondence.options import (
    DEFAULT_OPERATOR,
    OPERATORS,
    ORIENTATIONS,
    CorrespondenceOptions,
)


def test_defaults():
    o = CorrespondenceOptions()
    assert o.k == (30, 40, 50) and (o.k_final, o.zoomout_step, o.final_step) == (150, 5, 10)
    assert o.operator == "auto" and o.orientation == "preserving" and DEFAULT_OPERATOR in OPERATORS
    assert (o.zoomout, o.icp, o.exact, o.proxy) == (True, False, False, None)


@pytest.mark.parametrize("k, want", [(30, (30,)), (30.0, (30,)), ([20, 10], (20, 10)),
                                     ((1,), (1,))])
def test_map_sizes_become_a_tuple_of_ints(k, want):
    got = CorrespondenceOptions(k=k).k
    assert got == want and all(type(x) is int for x in got)


@pytest.mark.parametrize("k", [0, -3, 30.5, (), (30, 0), [10, 2.5]])
def test_bad_map_sizes(k):
    with pytest.raises(ParameterError, match=r"^map sizes k must be positive integers, got "):
        CorrespondenceOptions(k=k)


@pytest.mark.parametrize("name", ["k_final", "zoomout_step", "final_step"])
def test_sizes_of_zoomout(name):
    assert getattr(CorrespondenceOptions(**{name: 1}), name) == 1
    with pytest.raises(ParameterError, match=rf"^{name} must be >= 1, got 0$"):
        CorrespondenceOptions(**{name: 0})


def test_operators_and_orientations():
    for op in ("auto",) + OPERATORS:
        assert CorrespondenceOptions(operator=op).operator == op
    for orient in ORIENTATIONS:
        assert CorrespondenceOptions(orientation=orient).orientation == orient
    with pytest.raises(ParameterError) as err:
        CorrespondenceOptions(operator="xyz")
    assert str(err.value) == ("unknown operator 'xyz'; choose one of ('auto', 'none', 'lbo', "
                              "'dep', 'dis', 'lbo+dep', 'lbo+dis')")
    with pytest.raises(ParameterError) as err:
        CorrespondenceOptions(orientation="sideways")
    assert str(err.value) == ("unknown orientation 'sideways'; choose one of ('preserving', "
                              "'reversing', 'none')")


@pytest.mark.parametrize("c, ok", [(1e-9, True), (0.999, True), (0.0, False), (1.0, False)])
def test_c_lies_in_the_open_unit_interval(c, ok):
    if ok:
        assert CorrespondenceOptions(c=c).c == c
    else:
        with pytest.raises(ParameterError, match=rf"^c must be in \(0, 1\), got {c!r}$"):
            CorrespondenceOptions(c=c)


@pytest.mark.parametrize("delta, ok", [(1.0, True), (1e-9, True), (0.0, False), (1.5, False)])
def test_delta_lies_in_the_half_open_unit_interval(delta, ok):
    if ok:
        assert CorrespondenceOptions(delta=delta).delta == delta
    else:
        with pytest.raises(ParameterError, match=rf"^delta must be in \(0, 1\], got {delta!r}$"):
            CorrespondenceOptions(delta=delta)


def test_exact_and_a_proxy_exclude_each_other():
    assert CorrespondenceOptions(exact=True).exact
    assert CorrespondenceOptions(proxy=500).proxy == 500
    with pytest.raises(ParameterError, match=r"^exact and proxy exclude each other$"):
        CorrespondenceOptions(exact=True, proxy=500)


def test_to_dict_is_every_field_as_json():
    o = CorrespondenceOptions(k=(20, 30), operator="lbo", n_keep=6)
    d = o.to_dict()
    assert list(d) == [f.name for f in dataclasses.fields(CorrespondenceOptions)]
    assert d["k"] == [20, 30] and type(d["k"]) is list
    assert d["operator"] == "lbo" and d["n_keep"] == 6 and d["c"] == 0.1
    assert json.loads(json.dumps(d)) == d
    assert CorrespondenceOptions(**{**d, "k": tuple(d["k"])}) == o      # round trip
