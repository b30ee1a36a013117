"""The CSV writer writes exactly what numpy.savetxt writes."""

import io

import numpy as np

from flexlab.runs import write_csv_rows


def test_the_text_is_numpys_savetxt():
    rng = np.random.default_rng(5)
    data = rng.normal(size=(4321, 7)) * 10.0 ** rng.integers(-12, 12, size=(4321, 7))
    data[3, 2], data[7, 1], data[9, 0], data[11, 5] = np.nan, np.inf, -np.inf, -0.0
    data[:, 0] = np.arange(4321) * 1e-3
    ours, ref = io.StringIO(), io.StringIO()
    write_csv_rows(ours, data, "time_s,a,b,c,d,e,f", block_rows=1000)
    np.savetxt(ref, data, delimiter=",", header="time_s,a,b,c,d,e,f", comments="",
               fmt="%.10g")
    assert ours.getvalue() == ref.getvalue()
