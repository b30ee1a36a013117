"""The studio in a real browser: headless Chromium drives the page served by the CLI.

Debian's ``chromium`` runs through Playwright (no browser download); CI installs it
(``.ci/run``), and there the test fails rather than skips when it is missing.
"""

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import flexlab
from flexlab.interactive.view import trace_columns

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def _require(what: str, install: str):
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing in CI: {install}")
    pytest.skip(f"{what} not installed ({install})")


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _require("playwright", 'pip install -e ".[test]"')
    if not os.path.exists(CHROMIUM):
        _require("Chromium", "apt-get install -y chromium")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def studio_url(tmp_path_factory):
    """``flexlab studio --lab rotary-flexible-link --port 0 --no-browser`` as a subprocess."""
    log = tmp_path_factory.mktemp("studio") / "log.csv"
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from flexlab.cli import main; sys.exit(main())",
         "studio", "--lab", "rotary-flexible-link", "--port", "0", "--no-browser",
         "--log", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "flexlab studio: rotary-flexible-link at http://127.0.0.1:" in line, \
            line + proc.stderr.read()
        yield line.split(" at ")[1].split()[0], log
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _evaluation(page) -> int:
    return int(page.locator("#status").get_attribute("data-evaluation"))


def _wait_for(page, n: int, timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while _evaluation(page) < n:
        assert time.monotonic() < end, f"the page never showed design #{n}"
        time.sleep(0.1)


def _table(page) -> dict[str, float]:
    cells = page.locator('td[data-col="value"]')
    return {cells.nth(i).get_attribute("data-spec"): float(cells.nth(i).get_attribute(
        "data-value")) for i in range(cells.count())}


def _source(page, name: str) -> dict[str, np.ndarray]:
    data = page.evaluate("""(name) => {
        const s = Bokeh.documents[0].get_model_by_name(name);
        const out = {}; for (const k of Object.keys(s.data)) out[k] = Array.from(s.data[k]);
        return out; }""", name)
    return {k: np.asarray(v, dtype=float) for k, v in data.items()}


def test_a_slider_move_redraws_the_plot_and_the_table_with_the_librarys_numbers(
        browser, studio_url):
    url, log = studio_url
    page = browser.new_page(viewport={"width": 1400, "height": 1400})
    page.goto(url)
    page.wait_for_selector("#status", timeout=90_000)
    _wait_for(page, 1)
    before_table, before_plot = _table(page), _source(page, "sim")
    first = _evaluation(page)
    handle = page.locator(".knob-q1 .noUi-handle")
    handle.focus()
    for _ in range(100):  # +1.00 on the log10 slider: q1 from 1 to 10
        page.keyboard.press("ArrowRight")
    end = time.monotonic() + 60
    while page.locator(".knob-q1 input").input_value() != "10":
        assert time.monotonic() < end, page.locator(".knob-q1 input").input_value()
        time.sleep(0.1)
    _wait_for(page, first + 1)
    time.sleep(1.0)  # the last keyboard steps' updates
    q1 = float(page.locator(".knob-q1 input").input_value())
    assert q1 == 10.0
    expected = flexlab.simulate("rotary-flexible-link", {"q1": q1})
    table = _table(page)
    assert table != before_table
    for key, spec in expected.specs.items():
        assert table[key] == pytest.approx(spec.value, rel=1e-12), key
    plot = _source(page, "sim")
    ref = trace_columns(expected)
    assert not np.allclose(plot["position"], before_plot["position"])
    np.testing.assert_allclose(plot["t"], ref["t"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plot["position"], ref["position"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plot["deflection"], ref["deflection"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plot["voltage"], ref["voltage"], rtol=1e-12, atol=1e-12)
    gain = page.locator("#gain").get_attribute("data-gain")
    np.testing.assert_allclose(json.loads(gain), expected.run.meta["controller"]["K"], rtol=1e-12)
    assert log.read_text().splitlines()[0].startswith("time_utc,lab,q,r,K,")
    page.close()


def test_a_bad_entry_shows_the_message_and_the_last_good_design_stays(browser, studio_url):
    url, _ = studio_url
    page = browser.new_page(viewport={"width": 1400, "height": 1400})
    page.goto(url)
    page.wait_for_selector("#status", timeout=90_000)
    _wait_for(page, 1)
    before = _table(page)
    entry = page.locator(".knob-r input")
    entry.fill("-1")
    entry.press("Enter")
    error = page.locator('.knob-error[data-knob="r"]')
    error.wait_for(timeout=30_000)
    assert error.inner_text() == "input weight R must be positive; got -1"
    assert page.locator('.knob-error[data-knob="q1"]').count() == 0
    assert _table(page) == before
    page.close()
