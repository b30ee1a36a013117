"""Reading recorded signals: CSV column conventions, QUARC-style MAT, round trips."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import savemat

from flexlab.datafiles import read_run, read_signal
from flexlab.errors import DataError
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.runs import Run

RNG = np.random.default_rng(11)
T = np.arange(0.0, 5.0, 1e-3)
ALPHA = 0.002 + 0.05 * np.exp(-0.36 * T) * np.cos(17.8 * T) + RNG.normal(0, 2e-4, T.size)


def write_csv(path, header, columns, delimiter=","):
    rows = [delimiter.join(f"{v:.12g}" for v in row) for row in zip(*columns, strict=True)]
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


@pytest.mark.parametrize("header, scale, delimiter", [
    ("time_s,alpha_rad", 1.0, ","),
    ("t,alpha_deg", np.degrees(1.0), ","),
    ("Time (s),Alpha (deg)", np.degrees(1.0), ","),
    ("t_s;alpha [rad]", 1.0, ";"),
    ("# time_s\talpha_deg", np.degrees(1.0), "\t"),
])
def test_csv_column_conventions(tmp_path, header, scale, delimiter):
    p = write_csv(tmp_path / "rec.csv", header, [T, ALPHA * scale], delimiter)
    t, alpha, what = read_signal(p)
    np.testing.assert_allclose(t, T, atol=1e-12)
    np.testing.assert_allclose(alpha, ALPHA, rtol=1e-9, atol=1e-12)
    assert what.startswith("alpha from column") and "rec.csv" in what and "5000 samples" in what


def test_time_in_milliseconds(tmp_path):
    p = write_csv(tmp_path / "ms.csv", "time [ms],alpha_rad", [T * 1e3, ALPHA])
    np.testing.assert_allclose(read_signal(p)[0], T, atol=1e-12)


def test_degrees_and_radians_identify_the_same(tmp_path):
    deg = write_csv(tmp_path / "deg.csv", "time_s,alpha_deg", [T, np.degrees(ALPHA)])
    rad = write_csv(tmp_path / "rad.csv", "time_s,alpha_rad", [T, ALPHA])
    t1, a1, what = read_signal(deg)
    t2, a2, _ = read_signal(rad)
    assert "(deg -> rad)" in what
    r1 = identify_free_oscillation(t1, a1, inertia=3.8e-3)
    r2 = identify_free_oscillation(t2, a2, inertia=3.8e-3)
    assert r1.natural_frequency_rad_s == pytest.approx(r2.natural_frequency_rad_s, rel=1e-9)
    assert r1.damping_ratio == pytest.approx(r2.damping_ratio, rel=1e-6)
    assert r1.natural_frequency_rad_s == pytest.approx(17.8, rel=0.005)


def test_plain_name_needs_a_unit(tmp_path):
    p = write_csv(tmp_path / "plain.csv", "time,alpha", [T, np.degrees(ALPHA)])
    with pytest.raises(DataError) as exc:
        read_signal(p)
    assert str(exc.value) == ("plain.csv: column 'alpha' has no unit; rename it alpha_rad or "
                              "alpha_deg, or give the unit (--units rad|deg on the command "
                              "line, units= in Python)")
    np.testing.assert_allclose(read_signal(p, units="deg")[1], ALPHA, rtol=1e-9, atol=1e-12)


def test_other_signals_and_aliases(tmp_path):
    p = write_csv(tmp_path / "v.csv", "time_s,vm (V),theta_dot (deg/s)", [T, ALPHA, ALPHA])
    np.testing.assert_allclose(read_signal(p, signal="voltage")[1], ALPHA, rtol=1e-9)
    np.testing.assert_allclose(read_signal(p, signal="theta_dot")[1], np.radians(ALPHA),
                               rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("content, message", [
    ("", "bad.csv is empty"),
    ("\n\n", "bad.csv is empty"),
    ("0,1\n1,2\n", "bad.csv has no header row; the first line must name the columns"),
    ("time_s,alpha_rad\n" + "0,1\n" * 5, "bad.csv has only 5 data rows; at least 10 needed"),
    ("x,alpha_rad\n" + "0,1\n" * 12,
     "bad.csv has no time column (time, time_s, t, 'time (s)'); columns found: x, alpha_rad"),
    ("time_s,theta_rad\n" + "0,1\n" * 12,
     "bad.csv has no column for 'alpha'; columns found: time_s, theta_rad"),
    ("time_s,alpha_rad\n" + "0,1\n" * 3 + "0.5,abc\n" + "1,1\n" * 8,
     "bad.csv, line 5: non-numeric value 'abc' in column 'alpha_rad'"),
    ("time_s,alpha_rad\n" + "0,1\n" * 3 + "0.5\n" + "1,1\n" * 8,
     "bad.csv, line 5: 1 fields, the header has 2"),
    ("time_s,alpha_furlong\n" + "0,1\n" * 12,
     "bad.csv has no column for 'alpha'; columns found: time_s, alpha_furlong"),
    ("time_s,alpha (furlong)\n" + "0,1\n" * 12, "bad.csv: unknown unit 'furlong' in column"),
    ("time_s,alpha_m\n" + "0,1\n" * 12,
     "bad.csv: column 'alpha_m' is in m, a length unit, but alpha is an angle"),
    ("time_s,alpha_rad\n" + "".join(f"{i % 6},1\n" for i in range(12)),
     "bad.csv: time is not increasing at sample 6 (5 s then 0 s)"),
    ("time_s,alpha_rad\n" + "".join(f"{i},{'nan' if i == 4 else 1}\n" for i in range(12)),
     "bad.csv: alpha has 1 NaN or infinite values (first at sample 4)"),
])
def test_bad_csv(tmp_path, content, message):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    with pytest.raises(DataError) as exc:
        read_signal(p)
    assert str(exc.value).startswith(message)


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(DataError, match="data file not found: .*nothing.csv"):
        read_signal(tmp_path / "nothing.csv")
    (tmp_path / "rec.txt").write_text("time_s,alpha_rad\n")
    with pytest.raises(DataError) as exc:
        read_signal(tmp_path / "rec.txt")
    assert str(exc.value) == "unsupported file type '.txt' for rec.txt; supported: .csv, .mat, .npz"


# --- MAT ------------------------------------------------------------------------
@pytest.mark.parametrize("layout", ["column", "row"])
def test_mat_time_as_column_or_row(tmp_path, layout):
    data = np.column_stack([T, np.degrees(ALPHA)])
    savemat(tmp_path / "q.mat", {"data_alpha": data if layout == "column" else data.T})
    t, alpha, what = read_signal(tmp_path / "q.mat")
    np.testing.assert_allclose(t, T)
    np.testing.assert_allclose(alpha, ALPHA, rtol=1e-12, atol=1e-15)
    assert what == "alpha from variable 'data_alpha' of q.mat (deg -> rad), 5000 samples"


def test_mat_three_columns_units_and_structure(tmp_path):
    theta = 0.3 * np.sin(T)
    savemat(tmp_path / "th.mat", {
        "data_theta": np.column_stack([T, np.full(T.size, 20.0), np.degrees(theta)]),
        "data_vm": np.column_stack([T, 2 * theta]),
        "data_alpha": {"time": T[:, None], "signals": {"values": ALPHA[:, None]}},
    })
    p = tmp_path / "th.mat"
    np.testing.assert_allclose(read_signal(p, signal="theta")[1], theta, atol=1e-15)
    np.testing.assert_allclose(read_signal(p, signal="setpoint")[1], np.radians(20.0))
    np.testing.assert_allclose(read_signal(p, signal="voltage")[1], 2 * theta)  # volts as is
    np.testing.assert_allclose(read_signal(p, mat_units="rad")[1], ALPHA)  # structure with time
    with pytest.raises(DataError) as exc:
        read_signal(p, signal="alpha_dot")
    assert str(exc.value) == ("th.mat has no variable 'data_alpha_dot'; variables found: "
                              "data_alpha, data_theta, data_vm")
    with pytest.raises(DataError, match="mat_units must be 'deg' or 'rad', got 'grad'"):
        read_signal(p, mat_units="grad")


def test_not_a_mat_file(tmp_path):
    (tmp_path / "x.mat").write_text("hello")
    with pytest.raises(DataError, match="cannot read x.mat as a MAT file"):
        read_signal(tmp_path / "x.mat")


# --- round trips with Run -------------------------------------------------------
@pytest.fixture
def run():
    theta = 0.2 * np.sin(2 * T)
    return Run(T, {"theta": theta, "alpha": ALPHA, "voltage": 3 * np.cos(T),
                   "theta_dot": 0.4 * np.cos(2 * T), "x_c": 0.01 * T}, {"lab": "test"})


@pytest.mark.parametrize("ext", ["csv", "mat", "npz"])
def test_round_trip(tmp_path, run, ext):
    path = getattr(run, f"to_{ext}")(tmp_path / f"run.{ext}")
    t, alpha, _ = read_signal(path)
    np.testing.assert_allclose(t, run.time)
    np.testing.assert_allclose(alpha, run["alpha"], rtol=1e-9, atol=1e-12)
    back = read_run(path)
    expected = {"theta", "alpha", "voltage", "theta_dot"} if ext == "mat" else set(run.names)
    assert set(back.names) == expected  # MAT: the QUARC scope signals and the velocities
    for name in expected:
        np.testing.assert_allclose(back[name], run[name], rtol=1e-9, atol=1e-12)


def test_read_run_refuses_unitless_angle(tmp_path):
    p = write_csv(tmp_path / "r.csv", "time_s,theta,foo", [T, ALPHA, ALPHA])
    with pytest.raises(DataError, match="r.csv: column 'theta' has no unit; rename it theta_rad"):
        read_run(p)
    p = write_csv(tmp_path / "r2.csv", "time_s,theta_deg,foo", [T, ALPHA, ALPHA])
    back = read_run(p)
    np.testing.assert_allclose(back["theta"], np.radians(ALPHA), atol=1e-15)
    np.testing.assert_allclose(back["foo"], ALPHA)  # unknown signal: kept as written


# --- ambiguous columns, the same record twice, broken NPZ files ------------------------
def test_two_columns_for_one_signal_are_ambiguous(tmp_path):
    p = write_csv(tmp_path / "both.csv", "time_s,alpha_deg,alpha_rad", [T, np.degrees(ALPHA),
                                                                        ALPHA])
    with pytest.raises(DataError) as exc:
        read_signal(p)
    assert str(exc.value) == ("both.csv has 2 columns for 'alpha' ('alpha_deg', 'alpha_rad'): "
                              "ambiguous; choose one with --units deg or --units rad (units= in "
                              "Python)")
    for choice in ({"units": "rad"}, {"units": "deg"}, {"signal": "alpha_rad"},
                   {"signal": "alpha_deg"}):
        np.testing.assert_allclose(read_signal(p, **choice)[1], ALPHA, rtol=1e-9, atol=1e-12)
    with pytest.raises(DataError, match="names the unit deg, but the unit rad was given too"):
        read_signal(p, signal="alpha_deg", units="rad")


def test_a_column_named_twice_is_refused(tmp_path):
    p = write_csv(tmp_path / "twice.csv", "time_s,alpha_rad,alpha_rad", [T, ALPHA, ALPHA])
    for reader in (read_signal, read_run):
        with pytest.raises(DataError, match="twice.csv: column 'alpha_rad' appears twice in the "
                           "header"):
            reader(p)


def test_the_same_record_twice_is_refused(tmp_path):
    from flexlab.datafiles import read_signals

    a = write_csv(tmp_path / "a.csv", "time_s,alpha_rad", [T, ALPHA])
    (tmp_path / "sub").mkdir()
    link = tmp_path / "sub" / "link.csv"
    link.symlink_to(a)
    with pytest.raises(DataError, match=r"^a.csv is given twice; each record counts once"):
        read_signals([a, a])
    with pytest.raises(DataError, match=r"link.csv is given twice \(as '.*a.csv' and "
                       r"'.*link.csv'\)"):
        read_signals([a, link])
    copy = write_csv(tmp_path / "copy.csv", "time_s,alpha_rad", [T, ALPHA])
    with pytest.raises(DataError, match="copy.csv holds the same samples as .*a.csv; a copy "
                       "would count one record twice"):
        read_signals([a, copy])
    other = write_csv(tmp_path / "b.csv", "time_s,alpha_rad", [T, 0.5 * ALPHA])
    assert len(read_signals([a, other])) == 2


@pytest.mark.parametrize("arrays, fragment", [
    (None, "is not an NPZ file (not a zip archive of numpy arrays)"),
    ({"alpha": ALPHA}, "has no 'time' array; arrays found: alpha"),
    ({"time": T, "alpha": ALPHA[:10]}, "alpha has 10 samples, time has 5000"),
    ({"time": T, "alpha": ALPHA, "meta": np.array("{not json")}, "its 'meta' array is not JSON"),
    ({"time": T, "alpha": ALPHA, "meta": np.array("[1, 2]")}, "'meta' array is not a JSON object"),
    ({"time": np.zeros((3, 3)), "alpha": ALPHA}, "time has shape (3, 3); expected one value per "
     "sample"),
    ({"time": T, "alpha": ALPHA.astype(complex)}, "alpha holds complex numbers"),
    ({"time": T, "alpha": np.array(["a"] * T.size)}, "alpha is not numeric"),
    ({"time": T, "alpha": np.array([object()] * T.size)}, "holds Python objects (pickled "
     "arrays), which flexlab does not load"),
])
def test_broken_npz_files(tmp_path, arrays, fragment):
    p = tmp_path / "bad.npz"
    if arrays is None:
        p.write_text("hello")
    else:
        np.savez(p, **arrays)
    with pytest.raises(DataError) as exc:
        read_signal(p)
    assert fragment in str(exc.value)


def test_a_folder_is_not_a_data_file(tmp_path):
    (tmp_path / "x.csv").mkdir()
    with pytest.raises(DataError, match="x.csv is a folder, not a data file"):
        read_signal(tmp_path / "x.csv")
