"""report.html renders in a real headless Chromium (Debian's chromium; .ci/run installs it): every image loads,
the failure viewer's included, and no link is broken. Skips with a reason where no browser is installed. Slow (the
whole tiny run, then a browser per check); CI runs it."""

from __future__ import annotations

import base64

import pytest
from browser import broken_links, check_report, render_check, require_chromium


@pytest.fixture(scope="module")
def report(tiny_run):
    """The shared tiny run's report (read only): the baseline and both methods' combinations, their figures."""
    require_chromium()
    return tiny_run / "synthetic" / "report.html"


@pytest.mark.slow
def test_report_renders_in_chromium(report):
    html = report.read_text()
    assert "Failure viewer" in html and html.count("data:image/png;base64,") >= 4
    result = check_report(report, min_images=4)  # CDFs, errors, the viewer's largest and typical pairs
    assert result["n"] == html.count("<img ")


@pytest.mark.slow
def test_the_check_catches_a_broken_image_and_a_broken_link(report, tmp_path):
    broken = tmp_path / "broken.html"
    bad_png = base64.b64encode(b"\x89PNG\r\n\x1a\nnot really").decode()
    html = report.read_text().replace("</body>", f'<img alt="bad" src="data:image/png;base64,{bad_png}">'
                                      '<a href="missing.md">x</a><a href="#nowhere">y</a></body>')
    broken.write_text(html)
    assert render_check(broken)["broken"] == ["bad"]
    assert len(broken_links(broken)) == 2
