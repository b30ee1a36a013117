"""QUARC's To File layout (first row time, often ``ans``) and the choice of a MAT variable."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from flexlab.datafiles import read_run, read_signal
from flexlab.errors import DataError
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.runs import Run

RNG = np.random.default_rng(3)
T = np.arange(0.0, 5.0, 1e-3)
ALPHA = 0.002 + 0.05 * np.exp(-0.36 * T) * np.cos(17.8 * T) + RNG.normal(0, 2e-4, T.size)
THETA = 0.01 * np.sin(3 * T)


def to_file(path, rows, name="ans"):
    savemat(path, {name: np.vstack(rows)})
    return path


def test_a_quarc_ans_matrix_gives_the_same_stiffness_as_the_csv(tmp_path):
    """ans, 3 x N, first row time (theta and alpha in degrees, as the lab model records)."""
    mat = to_file(tmp_path / "free.mat", [T, np.degrees(THETA), np.degrees(ALPHA)])
    csv = Run(T, {"theta": THETA, "alpha": ALPHA}).to_csv(tmp_path / "free.csv")
    t1, a1, what = read_signal(mat, var="ans:3")
    assert what == ("alpha from variable 'ans' (row 3, To File layout) of free.mat "
                    "(deg -> rad), 5000 samples")
    t2, a2, _ = read_signal(csv)
    k1 = identify_free_oscillation(t1, a1, inertia=3.8e-3).stiffness
    k2 = identify_free_oscillation(t2, a2, inertia=3.8e-3).stiffness
    assert k1 == pytest.approx(k2, rel=1e-8)
    assert k1 == pytest.approx(3.8e-3 * 17.8**2, rel=0.01)


def test_one_signal_in_ans_needs_no_row(tmp_path):
    mat = to_file(tmp_path / "a.mat", [T, np.degrees(ALPHA)])
    t, a, what = read_signal(mat)  # the only matrix of the file
    np.testing.assert_allclose(a, ALPHA, rtol=1e-12)
    assert "variable 'ans' (To File layout)" in what


def test_several_rows_and_no_names_ask_which(tmp_path):
    mat = to_file(tmp_path / "a.mat", [T, np.degrees(THETA), np.degrees(ALPHA)])
    with pytest.raises(DataError) as exc:
        read_signal(mat)
    assert str(exc.value) == ("a.mat: ans holds 2 signals besides time (rows 2-3) and does not "
                              "say which is alpha; choose one with --var ans:2, ans:3 (var= in "
                              "Python)")
    with pytest.raises(DataError, match=r"a.mat: ans has rows 1-3 \(row 1 is time\); got row 4"):
        read_signal(mat, var="ans:4")
    with pytest.raises(DataError, match="row 1 is time; the values start at row 2"):
        read_signal(mat, var="ans:1")
    with pytest.raises(DataError, match="the row must be a whole number"):
        read_signal(mat, var="ans:x")


def test_several_variables_are_listed(tmp_path):
    savemat(tmp_path / "two.mat", {"ans": np.vstack([T, ALPHA]), "rec2": np.vstack([T, ALPHA]),
                                   "note": "hello"})
    with pytest.raises(DataError) as exc:
        read_signal(tmp_path / "two.mat")
    assert str(exc.value) == ("two.mat has no variable 'data_alpha'; it has several that could "
                              "hold alpha: ans (2 x 5000), rec2 (2 x 5000); choose one with "
                              "--var NAME (var= in Python)")
    np.testing.assert_allclose(read_signal(tmp_path / "two.mat", var="rec2",
                                           mat_units="rad")[1], ALPHA)
    with pytest.raises(DataError, match="two.mat has no variable 'nope'; variables found: ans, "
                       "note, rec2"):
        read_signal(tmp_path / "two.mat", var="nope")
    with pytest.raises(DataError, match="--var chooses a variable of a MAT file"):
        read_signal(Run(T, {"alpha": ALPHA}).to_csv(tmp_path / "a.csv"), var="ans")


def test_flexlab_writes_the_to_file_layout_and_reads_it_back(tmp_path):
    run = Run(T, {"theta": THETA, "alpha": ALPHA, "voltage": 2 * np.cos(T)})
    p = run.to_mat(tmp_path / "tf.mat", layout="to-file")
    raw = loadmat(p)
    assert raw["ans"].shape == (4, T.size)
    assert str(raw["ans_rows"][0]) == "time_s,theta_deg,alpha_deg,voltage_V"
    np.testing.assert_allclose(raw["ans"][2], np.degrees(ALPHA))
    t, a, what = read_signal(p)  # the row names say where alpha is
    np.testing.assert_allclose(a, ALPHA, rtol=1e-12)
    assert what == "alpha from variable 'ans' (row 3, To File layout) of tf.mat (deg -> rad), " \
                   "5000 samples"
    back = read_run(p)
    for name in ("theta", "alpha", "voltage"):
        np.testing.assert_allclose(back[name], run[name], rtol=1e-12, atol=1e-15)


def test_cart_runs_are_written_in_millimetres_as_the_scopes(tmp_path):
    x2 = 0.01 * np.sin(T)
    p = Run(T, {"x_2": x2}).to_mat(tmp_path / "cart.mat", layout="to-file", var="rec")
    raw = loadmat(p)
    assert str(raw["rec_rows"][0]) == "time_s,x_2_mm"
    np.testing.assert_allclose(raw["rec"][1], 1e3 * x2)
    np.testing.assert_allclose(read_signal(p, signal="x_2")[1], x2, rtol=1e-12)
    with pytest.raises(DataError, match="a MAT variable name must be a valid identifier"):
        Run(T, {"x_2": x2}).to_mat(tmp_path / "c.mat", layout="to-file", var="my var")
    with pytest.raises(DataError, match="unknown MAT layout 'array'"):
        Run(T, {"x_2": x2}).to_mat(tmp_path / "c.mat", layout="array")


@pytest.mark.parametrize("content, fragment", [
    ({"data_alpha": np.column_stack([T, ALPHA + 1j * ALPHA])}, "data_alpha holds complex "
     "numbers; a measured record is real"),
    ({"ans": np.vstack([T, ALPHA]).astype(complex)}, "ans holds complex numbers"),
])
def test_complex_data_are_refused(tmp_path, content, fragment):
    savemat(tmp_path / "c.mat", content)
    with pytest.raises(DataError, match=fragment):
        read_signal(tmp_path / "c.mat")


def test_a_matlab_73_file_gets_an_instruction(tmp_path):
    p = tmp_path / "v73.mat"
    p.write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: x HDF5 schema 1.00 ."
                  + bytes(200))
    with pytest.raises(DataError, match=r"v73.mat is a MATLAB v7.3 \(HDF5\) file, which flexlab "
                       r"does not read; save it again in MATLAB with save\(..., '-v7'\)"):
        read_signal(p)
