"""Export of the model and the design for MATLAB users (.m, .mat, .json)."""

import json

import numpy as np
import pytest
from scipy.io import loadmat

from flexlab.design.lqi import lqi
from flexlab.design.lqr import lqr
from flexlab.errors import DataError, DesignError, SpecificationError
from flexlab.export import export_from_lab, export_from_results, write_export
from flexlab.labs import linear_flexible_joint as cart
from flexlab.labs import rotary_flexible_joint as joint

PRINT = "printf('%.17g\\n', {});"


def _numbers(text: str) -> np.ndarray:
    return np.array(text.split(), dtype=float)


@pytest.fixture(scope="module")
def cart_export():
    return export_from_lab("linear-flexible-joint")


def test_lab_design_of_the_cart_is_its_lqr_and_lqi(cart_export):
    params = cart.nominal_parameters()
    model = cart.linear_model(params)
    q, r = cart.LabConfig().weights()
    np.testing.assert_array_equal(cart_export.K, lqr(model, Q=np.diag(q), R=r).K)
    q5, r5 = cart.LabConfig().lqi_weights()
    d = lqi(model, Q=np.diag(q5), R=r5)
    assert cart_export.lqi["Ki"] == d.Ki
    np.testing.assert_array_equal(cart_export.Q, np.diag(q))
    assert cart_export.reference_states == ("x_c", "x_2")


def test_m_script_runs_in_octave_and_gives_flexlabs_numbers(cart_export, tmp_path, octave):
    write_export(cart_export, tmp_path / "cart_design.m")
    code = "cart_design; " + " ".join(PRINT.format(v) for v in
                                      ("K", "A", "B", "Q", "R", "Ki", "K_lqi", "real(poles)",
                                       "imag(poles)", "reference_direction"))
    got = _numbers(octave(tmp_path, code))
    e = cart_export
    want = np.concatenate([e.K.ravel(), e.model.A.T.ravel(), e.model.B.ravel(), e.Q.T.ravel(),
                           e.R.ravel(), [e.lqi["Ki"]], e.lqi["K"].ravel(), e.poles.real,
                           e.poles.imag, [1, 1, 0, 0]])
    assert got.shape == want.shape
    np.testing.assert_allclose(got[:4], e.K.ravel(), rtol=1e-9, atol=0)
    np.testing.assert_allclose(got, want, rtol=1e-15, atol=0)  # the same doubles


def test_m_script_names_and_closed_loop_in_octave(tmp_path, octave):
    e = export_from_lab("rotary-flexible-joint")
    write_export(e, tmp_path / "joint_design.m")
    out = octave(tmp_path, "joint_design; printf('%s\\n', state_names{:}); printf('%s\\n', lab);"
                           " printf('%.17g\\n', sort(real(eig(A - B*K))));")
    lines = out.split()
    assert lines[:5] == ["theta", "alpha", "theta_dot", "alpha_dot", "rotary-flexible-joint"]
    # Octave's own eigenvalues of A - B K are the lab's poles: zeta 0.75, wn 14 rad/s
    # (real part -10.5) and the workbook's -30, -40
    np.testing.assert_allclose(sorted(float(v) for v in lines[5:]), [-40, -30, -10.5, -10.5],
                               rtol=1e-8)


def test_mat_file_loads_in_octave_and_scipy(cart_export, tmp_path, octave):
    write_export(cart_export, tmp_path / "cart.mat")
    got = _numbers(octave(tmp_path, "x = load('cart.mat'); " + PRINT.format("x.K") + " "
                          + PRINT.format("x.Ki")))
    np.testing.assert_allclose(got, [*cart_export.K.ravel(), cart_export.lqi["Ki"]], rtol=1e-15)
    m = loadmat(tmp_path / "cart.mat")
    assert [str(s[0]) for s in m["state_names"].ravel()] == ["x_c", "x_2", "x_c_dot", "x_2_dot"]
    np.testing.assert_array_equal(m["poles"].ravel(), cart_export.poles)
    assert str(m["lab"][0]) == "linear-flexible-joint"


def test_json_round_trip(cart_export, tmp_path):
    path = write_export(cart_export, tmp_path / "cart.json")
    d = json.loads(path.read_text())
    np.testing.assert_array_equal(np.array(d["K"]), cart_export.K)
    assert d["poles"][0] == [cart_export.poles[0].real, cart_export.poles[0].imag]
    assert d["state_names"] == ["x_c", "x_2", "x_c_dot", "x_2_dot"]
    assert d["parameters"]["Ks"] == cart.nominal_parameters()["Ks"]


def test_a_given_gain_with_its_poles_and_no_weights(tmp_path):
    gain = [22.36, -19.51, 2.259, 0.5514]
    e = export_from_lab("rotary-flexible-link", gain=gain)
    assert e.Q is None and e.R is None and e.source == "gain given by the user"
    A, B = e.model.A, e.model.B
    np.testing.assert_allclose(np.sort_complex(e.poles),
                               np.sort_complex(np.linalg.eigvals(A - B @ np.array([gain]))))
    text = write_export(e, tmp_path / "link.m").read_text()
    assert "\nQ = " not in text and "K = [\n  22.36 -19.51 2.259 0.5514\n];" in text


def test_from_results_json(tmp_path):
    # a results.json as the lab writes it: model.to_dict() and design.to_dict()
    params = joint.nominal_parameters()
    model = joint.linear_model(params)
    from flexlab.design.place import place

    design = place(model, poles=[-12 + 16j, -12 - 16j, -30, -40])
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"lab": "rotary-flexible-joint",
                                "model": {**model.to_dict(), "parameters": params.as_dict()},
                                "design": design.to_dict()}))
    e = export_from_results(path)
    np.testing.assert_array_equal(e.K, design.K)
    np.testing.assert_array_equal(e.model.A, model.A)
    np.testing.assert_allclose(e.desired_poles, design.desired_poles)
    assert e.Q is None and e.reference_states == ("theta",)
    with pytest.raises(DataError, match=r"holds a rotary-flexible-joint run, not "
                       r"rotary-flexible-link; drop --lab or give that lab's results$"):
        export_from_results(path, lab="rotary-flexible-link")


def test_bad_inputs_get_one_clear_line(tmp_path):
    with pytest.raises(DesignError, match=r"^the rotary-flexible-link model has 4 states "
                       r"\(theta, alpha, theta_dot, alpha_dot\), so give 4 gains; got 3$"):
        export_from_lab("rotary-flexible-link", gain=[1, 2, 3])
    e = export_from_lab("rotary-flexible-link", gain=[1, 2, 3, 4])
    with pytest.raises(SpecificationError, match=r"^a MATLAB script is named NAME.m with NAME "
                       r"a letter followed by letters, digits or underscores; got "
                       r"'lab-out.m' \(e.g. flexlab_design.m\)$"):
        write_export(e, tmp_path / "lab-out.m")
    with pytest.raises(SpecificationError, match=r"^the export format is one of m, mat, json "
                       r"\(or a file ending in .m, .mat or .json\); got 'txt'$"):
        write_export(e, tmp_path / "k.txt")
    with pytest.raises(DataError, match=r"^no such file: "):
        export_from_results(tmp_path / "missing.json")
    (tmp_path / "other.json").write_text("{}")
    with pytest.raises(DataError, match=r"is not the results.json of a flexlab run"):
        export_from_results(tmp_path / "other.json")
    assert not (tmp_path / "lab-out.m").exists()


def test_export_design_is_what_the_cli_calls(tmp_path):
    from flexlab.export import export_design

    e, path = export_design(lab="rotary-flexible-joint", format="json",
                            out=tmp_path / "joint.json")
    assert json.loads(path.read_text())["lab"] == "rotary-flexible-joint"
    e2, path2 = export_design(results=None, lab="rotary-flexible-link", gain=[1, 2, 3, 4],
                              out=tmp_path / "link.mat")
    assert loadmat(path2)["K"].tolist() == [[1.0, 2.0, 3.0, 4.0]]
    with pytest.raises(SpecificationError, match=r"^--from results.json brings its own model "
                       r"and gain; drop --gain$"):
        export_design(results=path, gain=[1, 2, 3, 4], out=tmp_path / "x.m")
    with pytest.raises(SpecificationError, match=r"^give --lab LAB \(with --gain or the lab's "
                       r"own design\) or --from results.json$"):
        export_design(out=tmp_path / "x.m")
    with pytest.raises(SpecificationError, match=r"^--format m writes a .m file; --out is "
                       r"'x.json' \(name it e.g. flexlab_design.m\)$"):
        export_design(lab="rotary-flexible-joint", format="m", out=tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "x.m").exists()


def test_cli_export_m_runs_in_octave_with_flexlabs_gain(octave, tmp_path, capsys):
    from flexlab.cli import main
    from flexlab.lab_design import lab_design

    out = tmp_path / "joint_design.m"
    assert main(["export", "--lab", "rotary-flexible-joint", "--format", "m", "--out",
                 str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["file"] == str(out)
    printed = octave(tmp_path, "joint_design; printf('%.17g\\n', K);")
    K = np.array([float(v) for v in printed.split()])
    np.testing.assert_allclose(K, lab_design("rotary-flexible-joint").gain, rtol=1e-9, atol=0)
