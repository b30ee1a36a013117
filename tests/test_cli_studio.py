"""``flexlab studio``: bad input is one line and exit 2, before anything is served."""

from flexlab.cli import main


def test_unknown_lab_and_bad_port(capsys):
    assert main(["studio", "--lab", "nope", "--no-browser"]) == 2
    assert "unknown lab 'nope'" in capsys.readouterr().err
    assert main(["studio", "--lab", "rotary-flexible-link", "--port", "70000"]) == 2
    err = capsys.readouterr().err
    assert err == "flexlab: error: --port must be between 0 and 65535; got 70000\n"


def test_a_log_of_another_kind_is_refused_and_left_alone(tmp_path, capsys):
    log = tmp_path / "other.csv"
    log.write_text("time_utc,lab,q,r,K\nx,y,1,1,1\n")
    assert main(["studio", "--lab", "rotary-flexible-link", "--no-browser", "--log",
                 str(log)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"flexlab: error: tuning log {log} has the columns "
                          "'time_utc,lab,q,r,K', not 'time_utc,lab,q,r,K,settling_time_s,")
    assert log.read_text() == "time_utc,lab,q,r,K\nx,y,1,1,1\n"
