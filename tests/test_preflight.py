"""Options checked before any work: seeds and files to be written."""

from __future__ import annotations

import pytest

from flexlab.errors import OutputError, ParameterError
from flexlab.preflight import MAX_SEED, check_new_file, check_seed


@pytest.mark.parametrize("seed", [0, 7, MAX_SEED])
def test_good_seeds(seed):
    assert check_seed(seed) == seed


@pytest.mark.parametrize("seed, shown", [(-1, "-1"), (MAX_SEED + 1, str(MAX_SEED + 1)),
                                         (1.5, "1.5"), ("3", "'3'")])
def test_bad_seeds(seed, shown):
    with pytest.raises(ParameterError) as exc:
        check_seed(seed)
    assert str(exc.value) == f"--seed must be a whole number from 0 to {MAX_SEED}; got {shown}"


def test_new_file_checks(tmp_path):
    assert check_new_file(tmp_path / "a.png", option="--plot", suffixes=(".png",)) == \
        tmp_path / "a.png"
    with pytest.raises(OutputError, match=r"--plot .*a.jpg: expected a .png file name"):
        check_new_file(tmp_path / "a.jpg", option="--plot", suffixes=(".png",))
    with pytest.raises(OutputError, match="--log .* is a folder; give a file name inside it"):
        check_new_file(tmp_path, option="--log")
    with pytest.raises(OutputError, match=r"--log .*: the folder .*nope does not exist; create "
                       "it first"):
        check_new_file(tmp_path / "nope" / "log.csv", option="--log")
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="the folder .*f is not a folder"):
        check_new_file(tmp_path / "f" / "log.csv", option="--log")
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    try:
        with pytest.raises(OutputError, match=r"the folder .*ro is read-only \(mode 0555\)"):
            check_new_file(ro / "x.png", option="--plot")
    finally:
        ro.chmod(0o755)
    assert not (tmp_path / "nope").exists()
