"""Checking a self-contained HTML report in a real headless Chromium: every image loads, no link is broken."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

# Chromium as root in a container: no sandbox, no GPU, and nothing that reaches the network.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--virtual-time-budget=10000"]
_PROBE = ("<script>window.addEventListener('load',()=>{const im=[...document.images];"
          "document.body.setAttribute('data-check',JSON.stringify({n:im.length,"
          "broken:im.filter(i=>!(i.complete&&i.naturalWidth>0)).map(i=>i.alt)}));});</script>")


def chromium() -> str | None:
    return next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)


def require_chromium() -> str:
    path = chromium()
    if path is None:
        pytest.skip("no headless browser installed (apt-get install chromium; .ci/run installs it)")
    return path


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.ids = [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        for key in ("href", "src"):
            if a.get(key):
                self.refs.append((tag, key, a[key]))


def broken_links(html_path: Path) -> list[str]:
    """References that point nowhere: a missing anchor, a missing local file, or anything that needs the network
    (a self-contained report embeds its images as data: URIs)."""
    parser = _Refs()
    parser.feed(html_path.read_text())
    bad = []
    for tag, key, ref in parser.refs:
        if ref.startswith("data:"):
            continue
        if ref.startswith("#"):
            if ref[1:] not in parser.ids:
                bad.append(f"<{tag} {key}={ref}>: no such anchor")
        elif re.match(r"[a-z]+:", ref):
            bad.append(f"<{tag} {key}={ref[:60]}>: not self-contained")
        elif not (html_path.parent / ref.split("#")[0]).exists():
            bad.append(f"<{tag} {key}={ref}>: no such file")
    return bad


def render_check(html_path: Path) -> dict:
    """Open a copy of the page (with a probe script) in headless Chromium; {n: images, broken: [alt of each image
    that did not load]}."""
    browser = require_chromium()
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(html_path.read_text().replace("</body>", _PROBE + "</body>"))
        proc = subprocess.run([browser, *CHROMIUM_FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}", "--dump-dom",
                               page.as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'data-check="([^"]*)"', proc.stdout)
    assert m, f"Chromium rendered nothing (exit {proc.returncode}): {proc.stderr[-1500:]}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def check_report(html_path: Path, min_images: int = 1) -> dict:
    """Assert that the report renders in Chromium with every image loaded and no broken link."""
    assert broken_links(html_path) == []
    result = render_check(html_path)
    assert result["n"] >= min_images and result["broken"] == [], result
    return result
