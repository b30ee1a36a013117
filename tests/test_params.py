import pytest

from flexlab.errors import ParameterError
from flexlab.params import FLEXGAGE_BEAM, parse_assignments, rotary_flexible_link_nominal

NAMES = "Rm kt km Kg eta_g eta_m Jeq Beq ml Ll Jl Ks Bl".split()


def test_nominal_set_has_exactly_the_lab_names_and_workbook_values():
    p = rotary_flexible_link_nominal()
    assert list(p) == NAMES
    assert p.Beq == 0.004 and p.Jeq == 2.08e-3 and p.ml == 0.065 and p.Ll == 0.419
    assert p.Rm == 2.6 and p.kt == p.km == 7.68e-3 and p.Kg == 70 and p.Bl == 0
    assert p.eta_g == 0.9 and p.eta_m == 0.69
    assert p.Jl == pytest.approx(0.065 * 0.419**2 / 3, rel=1e-12)
    for rec in p.records.values():
        assert rec.unit and rec.source


def test_jl_follows_ml_and_ll_unless_set():
    p = rotary_flexible_link_nominal()
    q = p.replace(ml=0.1, Ll=0.5)
    assert q.Jl == pytest.approx(0.1 * 0.25 / 3)
    r = p.replace(Jl=0.005).replace(ml=0.2)
    assert r.Jl == 0.005  # explicitly set: no longer derived
    assert p.Jl == pytest.approx(3.80382e-3, rel=1e-5)  # the original is untouched


def test_replace_records_source_and_diff():
    p = rotary_flexible_link_nominal()
    q = p.replace(Ks=1.3, source="identified")
    assert q.records["Ks"].source == "identified"
    assert p.diff(q) == {"Ks": (1.12, 1.3)}


@pytest.mark.parametrize("name, value, message", [
    ("ml", -0.1, "ml (link mass, kg) must be positive; got -0.1"),
    ("Ll", 0.0, "Ll (link length, m) must be positive; got 0"),
    ("Jeq", -1.0, "must be positive"),
    ("Rm", 0.0, "Rm (motor armature resistance, Ohm) must be positive; got 0"),
    ("Ks", -2.0, "Ks (link stiffness, N*m/rad) must be positive; got -2"),
    ("eta_g", 1.5, "eta_g (gearbox efficiency, -) must lie in (0, 1]; got 1.5"),
    ("eta_m", 0.0, "must lie in (0, 1]"),
    ("Beq", -0.01, "must be zero or positive"),
])
def test_impossible_values_are_refused(name, value, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("*", r"\*").replace("[", r"\[").replace("]", r"\]")):
        rotary_flexible_link_nominal().replace(**{name: value})


def test_unknown_name_lists_known_names():
    with pytest.raises(ParameterError) as err:
        rotary_flexible_link_nominal().replace(Kss=1.0)
    assert str(err.value).startswith("unknown parameter 'Kss' for rotary-flexible-link nominal")
    assert "Rm kt km Kg eta_g eta_m Jeq Beq ml Ll Jl Ks Bl" in str(err.value)


def test_parameter_sets_are_immutable():
    p = rotary_flexible_link_nominal()
    with pytest.raises(AttributeError):
        p.Ks = 2.0


def test_parse_assignments():
    assert parse_assignments(["Ks=1.2", "Beq = 0.015"]) == {"Ks": 1.2, "Beq": 0.015}
    with pytest.raises(ParameterError, match="--set expects NAME=VALUE"):
        parse_assignments(["Ks"])
    with pytest.raises(ParameterError, match="--set Ks: value must be a number; got 'abc'"):
        parse_assignments(["Ks=abc"])


def test_beam_second_moment_matches_lab_value():
    assert FLEXGAGE_BEAM.I == pytest.approx(9.32e-13, rel=1e-3)


@pytest.mark.parametrize("name, value, message", [
    ("Ks", 1e308, "Ks (link stiffness, N*m/rad) must lie between 1e-06 and 10000 N*m/rad for a "
     "lab-scale rig; got 1e+308"),
    ("Jeq", 1e-300, "Jeq (equivalent servo inertia at the load gear, no load, kg*m^2) must lie "
     "between 1e-10 and 10 kg*m^2 for a lab-scale rig; got 1e-300"),
    ("ml", 1e200, "ml (link mass, kg) must lie between 1e-05 and 1000 kg for a lab-scale rig; "
     "got 1e+200"),
    ("Ll", 1e200, "Ll (link length, m) must lie between 1e-05 and 100 m for a lab-scale rig; "
     "got 1e+200"),
    ("Beq", 1e9, "Beq (equivalent viscous damping at the load gear, N*m/(rad/s)) must lie "
     "between 1e-09 and 100 N*m/(rad/s) for a lab-scale rig; got 1e+09"),
])
def test_implausible_magnitudes_are_refused_with_the_limits(name, value, message):
    with pytest.raises(ParameterError) as exc:
        rotary_flexible_link_nominal().replace(**{name: value})
    assert str(exc.value) == message


def test_plausible_extremes_and_zero_damping_are_accepted():
    p = rotary_flexible_link_nominal().replace(Ks=0.01, Beq=0.0, Bl=0.0)
    assert (p.Ks, p.Beq) == (0.01, 0.0)


def test_a_derived_value_out_of_range_names_its_inputs():
    with pytest.raises(ParameterError) as exc:
        rotary_flexible_link_nominal().replace(ml=500.0, Ll=50.0)
    assert str(exc.value) == ("Jl (link inertia about the pivot, kg*m^2) must lie between 1e-10 "
                              "and 10 kg*m^2 for a lab-scale rig; got 416667 (derived from ml, "
                              "Ll)")


def test_every_catalog_value_is_inside_its_range():
    from flexlab.labs import LABS
    from flexlab.params.core import plausible_range

    for info in LABS.values():
        for rec in info.load().nominal_parameters().records.values():
            limits = plausible_range(rec.unit, rec.kind, rec.bounds)
            if limits is not None and rec.value != 0:
                assert limits[0] <= abs(rec.value) <= limits[1], (info.id, rec.name)
