"""Open a page in a real headless Chromium (Debian's ``chromium``): console errors, images that
did not decode, and a screenshot to look at. Tests that need it skip, with the reason, where
Chromium is absent; ``.ci/run`` installs it."""

from __future__ import annotations

import html as html_lib
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

_PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(
  String(e.message || (e.target && (e.target.src || e.target.outerHTML)))), true);
const __err = console.error; console.error = (...a) => { window.__errors.push(a.join(' ')); __err(...a); };
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length;
  const count = document.getElementById('count');
  document.documentElement.setAttribute('data-check', JSON.stringify({
    errors: window.__errors, images: imgs.length, broken, count: count ? count.textContent : null}));
});
</script>"""


def chromium() -> str:
    """The Chromium binary, or skip the test with the reason."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("Chromium is not installed (apt-get install chromium; .ci/run installs it)")


def _run(args: list[str]) -> str:
    base = [
        chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        "--allow-file-access-from-files",
        "--virtual-time-budget=8000",
    ]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=120).stdout


def check_page(
    page: Path, screenshot: Path | None = None, width: int = 1280, height: int = 2000, query: str = ""
) -> dict:
    """Load ``page`` (with ``?query``) with a probe script injected: {'errors': [...], 'images': n,
    'broken': n, 'count': the text of #count or None}; writes a screenshot where asked."""
    probed = page.with_name(page.stem + ".probe.html")
    text = page.read_text(encoding="utf-8")
    probed.write_text(re.sub(r"<head>", "<head>" + _PROBE, text, count=1), encoding="utf-8")
    try:
        dom = _run(["--dump-dom", probed.resolve().as_uri() + (f"?{query}" if query else "")])
    finally:
        probed.unlink()
    found = re.search(r'data-check="([^"]*)"', dom)
    assert found, f"{page}: the page's load event never ran in Chromium (dump: {dom[:300]!r})"
    result = json.loads(html_lib.unescape(found.group(1)))
    if screenshot is not None:
        _run(
            [
                f"--screenshot={screenshot.resolve()}",
                f"--window-size={width},{height}",
                page.resolve().as_uri(),
            ]
        )
        assert screenshot.is_file() and screenshot.stat().st_size > 10_000, f"{screenshot}: no screenshot"
    return result
