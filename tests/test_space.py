"""Parameters and the search space: validation, encoding, decoding, freezing."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from mdopt import Choice, Float, FloatVector, Integer, SearchSpace, SpaceError, Subspace
from mdopt.optimizers.nevergrad_space import parametrization, unit_point
from mdopt.parameters import parameter_from_table


@pytest.mark.parametrize(
    ("make", "fragment"),
    [
        (lambda: Float("mass", "physical", 2.0, 1.0), "'mass': lower bound 2 must be below upper bound 1"),
        (lambda: Float("mass", "physical", 1.0, 1.0), "lower bound 1 must be below upper bound 1"),
        (lambda: Float("mass", "physical", 0.0, 1.0, init=3.0), "'mass': initial value 3 is outside its bounds"),
        (lambda: Float("gain", "control", 0.0, 1.0, log=True), "'gain': a log-scale parameter needs lower bound > 0"),
        (lambda: Float("mass", "hardware", 0.0, 1.0), "unknown subspace 'hardware'; choose one of: physical"),
        (lambda: FloatVector("line", "decision", 3, [0, 0, 2], [1, 1, 1]), "'line': lower bound 2 must be below"),
        (lambda: FloatVector("line", "decision", 3, 0.0, [1, 1]), "'line': upper bound has 2 elements, expected 3"),
        (lambda: FloatVector("line", "decision", 2, 0, 1, init=[0.5, 2]), "initial value 2 is outside"),
        (lambda: Integer("laps", "decision", 3, 1), "'laps': lower bound 3 must be below upper bound 1"),
        (lambda: Integer("laps", "decision", 1, 3, init=1.5), "'laps': initial value 1.5 is not an integer"),
        (lambda: Choice("ctrl", "control", ("a",)), "'ctrl': a choice needs at least two options"),
        (lambda: Choice("ctrl", "control", ("a", "b"), init="c"), "'ctrl': initial value 'c' is not one of: a, b"),
        (lambda: Float("mass", "physical", float("nan"), 1.0), "'mass': lower bound nan is not finite"),
    ],
)
def test_bad_specs_name_the_parameter(make, fragment):
    with pytest.raises(SpaceError, match=None) as raised:
        make()
    assert fragment in str(raised.value)


def test_table_picks_the_kind_from_its_keys():
    assert isinstance(parameter_from_table("a", {"subspace": "physical", "lower": 0, "upper": 1}), Float)
    assert isinstance(parameter_from_table("b", {"subspace": "decision", "size": 4, "lower": 0, "upper": 1}), FloatVector)
    assert isinstance(parameter_from_table("c", {"subspace": "control", "integer": True, "lower": 0, "upper": 9}), Integer)
    assert isinstance(parameter_from_table("d", {"subspace": "control", "choices": ["x", "y"]}), Choice)
    with pytest.raises(SpaceError, match="'a': unknown field.*uper"):
        parameter_from_table("a", {"subspace": "physical", "lower": 0, "uper": 1})
    with pytest.raises(SpaceError, match="'a': missing 'subspace'"):
        parameter_from_table("a", {"lower": 0, "upper": 1})
    with pytest.raises(SpaceError, match="'a': missing 'upper' bound"):
        parameter_from_table("a", {"subspace": "physical", "lower": 0})


def _space() -> SearchSpace:
    return SearchSpace(
        [
            Float("mass", Subspace.PHYSICAL, 3.0, 4.0, init=3.5),
            FloatVector("line", Subspace.DECISION, 3, -0.5, 0.5),
            Float("gain", Subspace.CONTROL, 0.1, 10.0, log=True),
            Choice("mode", Subspace.CONTROL, ("fast", "safe")),
        ]
    )


def test_space_encodes_decodes_and_maps_to_the_unit_box():
    space = _space()
    assert space.columns() == ["mass", "line[0]", "line[1]", "line[2]", "gain", "mode"]
    assert space.dimension == 6
    sampler = parametrization(space, 3)
    for _ in range(20):
        params = space.decode(unit_point(space, sampler.sample()))
        assert 3.0 <= params["mass"] <= 4.0
        assert np.all(np.abs(params["line"]) <= 0.5)
        unit = space.unit(params)
        assert unit.shape == (6,) and np.all((unit >= 0) & (unit <= 1))
        assert set(params.physical) == {"mass"} and set(params.control) == {"gain", "mode"}
        assert space.row(pickle.loads(pickle.dumps(params))) == space.row(params)
        assert space.row(params)[0] == params["mass"]
    initial = space.initial()
    assert initial["mass"] == 3.5 and initial["gain"] == pytest.approx(1.0) and initial["mode"] == "fast"
    assert space.unit(initial)[4] == pytest.approx(0.5)  # the geometric middle of a log range


def test_same_seed_same_samples_different_seed_different():
    def first_mass(seed: int) -> float:
        space = _space()
        return space.decode(unit_point(space, parametrization(space, seed).sample()))["mass"]

    assert first_mass(7) == first_mass(7) != first_mass(8)


def test_integers_and_choices_get_equal_slices_of_the_unit_box():
    laps = Integer("laps", "decision", 1, 3)
    assert [laps.from_unit(np.array([u])) for u in (0.0, 0.33, 0.34, 0.66, 0.67, 1.0)] == [1, 1, 2, 2, 3, 3]
    assert laps.from_unit(laps.unit(2)) == 2
    mode = Choice("mode", "control", ("a", "b"))
    assert [mode.from_unit(np.array([u])) for u in (0.0, 0.49, 0.5, 1.0)] == ["a", "a", "b", "b"]
    gain = Float("gain", "control", 0.01, 100.0, log=True)
    assert gain.from_unit(np.array([0.5])) == pytest.approx(1.0)
    assert gain.from_unit(gain.unit(3.7)) == pytest.approx(3.7)


def test_freezing_holds_a_subspace_at_its_initial_values():
    space = _space().freeze(["physical", "decision"])
    assert [p.name for p in space.free] == ["gain", "mode"]
    assert space.dimension == 2
    params = space.decode(unit_point(space, parametrization(space, 0).sample()))
    assert params["mass"] == 3.5
    assert np.all(params["line"] == 0.0)
    with pytest.raises(SpaceError, match="freezing control, decision, physical leaves no parameter"):
        _space().freeze(["physical", "decision", "control"])
    with pytest.raises(SpaceError, match="space.freeze: unknown subspace 'hardware'"):
        _space().freeze(["hardware"])


def test_space_rejects_repeated_and_missing_names():
    with pytest.raises(SpaceError, match="repeated in the search space: mass"):
        SearchSpace([Float("mass", "physical", 0, 1), Float("mass", "control", 0, 1)])
    with pytest.raises(SpaceError, match="no parameters"):
        SearchSpace([])
    with pytest.raises(SpaceError, match="unknown parameter 'nope'; parameters: mass, line, gain, mode"):
        _space()["nope"]


def test_by_subspace_is_plain_yaml_friendly():
    grouped = _space().by_subspace(_space().initial())
    assert grouped == {
        "physical": {"mass": 3.5},
        "decision": {"line": [0.0, 0.0, 0.0]},
        "control": {"gain": pytest.approx(1.0), "mode": "fast"},
    }


@pytest.mark.parametrize("frozen", [[], ["control"]])
def test_decoding_a_whole_vector_gives_each_parameters_own_mapping(frozen):
    # decode and unit map the linear coordinates all at once; the numbers must be those of
    # each parameter's own from_unit and unit, element by element, to the last bit.
    space = SearchSpace([
        Float("mass", "physical", 0.5, 3.0), Float("gain", "control", 0.01, 100.0, log=True),
        Integer("laps", "control", 1, 9), Choice("mode", "decision", ("a", "b", True)),
        FloatVector("line", "decision", 5, [0, -5, 1e-3, -1, 2], [1, 7, 2e3, 1, 3]), Float("lookahead", "control", -1, 1),
    ])
    space = space.freeze(frozen) if frozen else space
    rng = np.random.default_rng(1)
    for _ in range(500):
        unit = rng.random(space.dimension) * 1.2 - 0.1  # outside the box too: clipped
        params = space.decode(unit)
        clipped, position = np.clip(unit, 0.0, 1.0), 0
        for p in space.parameters:
            if p.name in space.frozen:
                assert np.array_equal(params[p.name], p.initial)
                continue
            expected = p.from_unit(clipped[position : position + p.width])
            position += p.width
            assert type(params[p.name]) is type(expected) and np.array_equal(params[p.name], expected), p.name
        assert np.array_equal(space.unit(params), np.concatenate([p.unit(params[p.name]) for p in space.free]))
    assert not params["line"].flags.writeable
    assert space.row(pickle.loads(pickle.dumps(space)).decode(unit)) == space.row(params)


@pytest.mark.parametrize("frozen", [[], ["control"]])
@pytest.mark.parametrize("mixed", [True, False])
def test_a_generation_decodes_and_maps_as_each_of_its_candidates(mixed, frozen):
    # decode_many, units and rows work on a whole generation at once (column by column, a float
    # array of the rows when every cell is a float): the numbers of decode, unit and row, one by one.
    others = [Integer("laps", "control", 1, 9), Choice("mode", "decision", ("a", "b"))] if mixed else []
    space = SearchSpace([
        Float("mass", "physical", 0.5, 3.0), Float("gain", "control", 0.01, 100.0, log=True), *others,
        FloatVector("line", "decision", 5, [0, -5, 1e-3, -1, 2], [1, 7, 2e3, 1, 3]),
    ])
    space = space.freeze(frozen) if frozen else space
    units = np.random.default_rng(2).random((24, space.dimension)) * 1.2 - 0.1
    generation = space.decode_many(list(units))
    one_by_one = [space.decode(unit) for unit in units]
    for params, alone in zip(generation, one_by_one, strict=True):
        assert params.values.keys() == alone.values.keys()
        for name, value in alone.values.items():
            assert type(params[name]) is type(value) and np.array_equal(params[name], value), name
    assert not generation[0]["line"].flags.writeable
    assert np.array_equal(space.units(generation), np.array([space.unit(p) for p in one_by_one]))
    rows = space.rows(generation)
    assert isinstance(rows, list) is mixed
    assert [list(row) for row in rows] == [space.row(p) for p in one_by_one]
    with pytest.raises(SpaceError, match=f"expected {space.dimension} coordinates, got 2"):
        space.decode_many([units[0], units[0][:2]])
