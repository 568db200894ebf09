"""The report as a person sees it: loaded in a real headless Chromium, no console error, every
figure decoded, and a screenshot (``GRIPFORCE_SCREENSHOTS=DIR`` keeps it to look at)."""

import os
from pathlib import Path

from gripforce.cli import main
from tests.browser import check_page


def test_the_report_loads_in_chromium_with_every_figure_decoded(tiny_run, learn_data, tmp_path):
    out = tmp_path / "report"
    assert main(["evaluate", "--run", str(tiny_run), "--data", str(learn_data), "--out", str(out)]) == 0
    shots = Path(os.environ.get("GRIPFORCE_SCREENSHOTS", tmp_path))
    shots.mkdir(parents=True, exist_ok=True)
    result = check_page(out / "report.html", shots / "report.png", height=3200)
    assert result["errors"] == []
    assert result["images"] == 7 and result["broken"] == 0
