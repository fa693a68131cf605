"""The study's interactive page (validation/study/html_page.py) in a real headless Chromium.

Debian's chromium and chromium-driver (installed by .ci/run), driven by selenium: the page loads
from a file:// URL without JavaScript errors (the browser log; a page with an error in its script
is shown to produce one, so the check can fail), the points are in the DOM, choosing another
parameter, quantity, mode class or status changes them by exactly the expected samples, and a
hovered point shows its sample. The rows are written by hand (no model run): every status, two
mode classes, censored and failed samples.
"""

import math
import shutil
import tempfile
import textwrap

import pandas as pd
import pytest

from validation.study.html_page import write_page
from validation.study.spec import read_study

CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    for exe in (CHROMIUM, DRIVER):  # installed by .ci/run: missing is a failure, not a skip
        assert shutil.which(exe), f"{exe} not found: apt-get install -y chromium chromium-driver"
    profile = tempfile.mkdtemp(prefix="railhunt-chromium-")
    options = Options()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    driver.set_window_size(1000, 800)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def rows():
    """Ten samples: crossings of two classes (one without V_nl), stable, unstable at V_min, failed."""
    out = []
    for i in range(10):
        status, cls, v = "crossings", ("bogie hunting" if i % 3 else "carbody hunting"), 80.0 + i
        if i == 7:
            status, cls, v = "stable", None, math.nan
        if i == 8:
            status, cls, v = "unstable_at_V_min", None, math.nan
        if i == 9:
            status, cls, v = "failed", None, math.nan
        out.append({"sample": i, "wheelset.gamma": 0.03 + 0.002 * i, "primary.k_x_p": 4e5 + 1e4 * (9 - i),
                    "status": status, "mode_class": cls, "V_cr_m_s": v, "frequency_hz": 1.0 + 0.1 * i,
                    "V_nl_m_s": 0.5 * v if i < 5 else math.nan, "nl_status": "converged" if i < 5 else "skipped",
                    "error": "ValueError: bad" if i == 9 else None})
    return pd.DataFrame(out)


def severe(driver):
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def severe_within(driver, text: str, timeout: float = 10.0) -> list:
    """The SEVERE browser-log entries, read until one mentions ``text`` or ``timeout`` s passed:
    the log reaches the driver asynchronously, so a script error of a page just loaded may not be
    in the first read (every read returns only the entries since the last one, so they are kept)."""
    import time

    entries, end = [], time.monotonic() + timeout
    while True:
        entries += severe(driver)
        if any(text in e["message"] for e in entries) or time.monotonic() > end:
            return entries
        time.sleep(0.1)


def points(driver):
    from selenium.webdriver.common.by import By

    return driver.find_elements(By.CSS_SELECTOR, "#plot .pt")


def test_page_in_headless_chromium(browser, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    (tmp_path / "s.toml").write_text(textwrap.dedent('''
        [study]
        name = "page"
        case = "suspended_wheelset_textbook"
        design = "lhs"
        samples = 10
        [parameters]
        "wheelset.gamma" = { range = [0.03, 0.05] }
        "primary.k_x_p" = { range = [4e5, 5e5] }
        '''))
    study = read_study(tmp_path / "s.toml")
    page = write_page(study, rows(), {"V_cr_m_s": 84.0, "mode_class": "bogie hunting"}, tmp_path / "study.html")
    text = page.read_text()
    assert "<script src" not in text and "http://" not in text.replace("http://www.w3.org/2000/svg", "")  # inline only
    browser.get(page.as_uri())
    assert severe(browser) == []
    by_id = lambda name: browser.find_element(By.ID, name)  # noqa: E731
    # 7 crossings + the stable and the unstable one at the range edges; the failed one is not drawn
    assert len(points(browser)) == 9
    assert by_id("xlabel").text.startswith("wheelset.gamma") and "9 of 10 samples plotted" in by_id("count").text
    cx = sorted(p.get_attribute("data-x") for p in points(browser))
    Select(by_id("param")).select_by_visible_text("primary.k_x_p")
    assert by_id("xlabel").text.startswith("primary.k_x_p")
    assert sorted(p.get_attribute("data-x") for p in points(browser)) != cx
    # classes: 0, 3, 6 are carbody hunting; unticking that class removes exactly those three
    labels = [e.get_attribute("value") for e in browser.find_elements(By.CSS_SELECTOR, "#classes input")]
    by_id(f"class-{labels.index('carbody hunting')}").click()
    shown = {int(p.get_attribute("data-sample")) for p in points(browser)}
    assert shown == {1, 2, 4, 5, 7, 8}
    by_id(f"class-{labels.index('carbody hunting')}").click()
    statuses = [e.get_attribute("value") for e in browser.find_elements(By.CSS_SELECTOR, "#statuses input")]
    by_id(f"status-{statuses.index('stable')}").click()
    assert {int(p.get_attribute("data-sample")) for p in points(browser)} == {0, 1, 2, 3, 4, 5, 6, 8}
    # V_nl: only the five samples that have one
    Select(by_id("quantity")).select_by_index(1)
    assert by_id("ylabel").text.startswith("nonlinear critical speed")
    assert {int(p.get_attribute("data-sample")) for p in points(browser)} == {0, 1, 2, 3, 4}
    target = next(p for p in points(browser) if p.get_attribute("data-sample") == "3")
    ActionChains(browser).move_to_element(target).perform()
    tip = by_id("tip")
    assert tip.is_displayed() and tip.text.startswith("sample 3\n") and "V_nl_m_s = 41.5000" in tip.text
    assert "primary.k_x_p = 4.6000e+5" in tip.text
    assert severe(browser) == []
    # the log check can fail: a script error is a SEVERE entry
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace('var D = JSON.parse(', 'var D = JSON.parse(undefinedName + '))
    browser.get(broken.as_uri())
    assert any("undefinedName" in e["message"] for e in severe_within(browser, "undefinedName"))
