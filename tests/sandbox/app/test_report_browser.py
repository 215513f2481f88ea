"""The HTML report as a real browser lays it out: headless Chromium renders the page and
the page measures itself (every image's rendered width, horizontal overflow).

Chromium is the Debian package ``chromium`` (``.ci/run`` installs it when missing); the
tests skip, saying why, only where no Chromium can be found. A screenshot of each
report is kept beside it, and under ``$CHUTE_ARTIFACTS`` when that is set (CI keeps
that folder)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from sandbox.app import report
from sandbox.app import sweep as sw
from tests.sandbox.app.test_sweep import TINY

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (Debian: apt-get install chromium)"
)

MEASURE = """<script>
window.addEventListener('load', () => {
  const root = document.documentElement;
  const imgs = [...document.images].map(im => {
    const box = im.getBoundingClientRect(), style = getComputedStyle(im.parentElement);
    const parent = im.parentElement.getBoundingClientRect().width
      - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
    return {alt: im.alt, width: box.width, natural: im.naturalWidth,
            parent: parent, top: box.top, inRow: !!im.closest('.row')};
  });
  const wide = [...document.body.querySelectorAll('*')].filter(
    e => e.getBoundingClientRect().right > root.clientWidth + 1 && !e.closest('table'))
    .map(e => e.tagName + (e.className ? '.' + e.className : ''));
  const out = document.createElement('pre');
  out.id = 'layout';
  out.textContent = JSON.stringify({scrollWidth: root.scrollWidth,
    clientWidth: root.clientWidth, images: imgs, wide: wide});
  document.body.appendChild(out);
});
</script>"""

FOUR = {
    **TINY,
    "name": "four",
    "chutes": [
        {"kind": "straight", "width_m": 0.06, "length_m": 0.2},
        {"kind": "widening", "top_width_m": 0.04, "width_m": 0.06, "length_m": 0.2,
         "widen_start_m": 0.05, "widen_end_m": 0.1},
        {"kind": "tapered", "width_m": 0.06, "outlet_width_m": 0.04, "length_m": 0.2,
         "taper_start_m": 0.05, "taper_end_m": 0.15},
        {"kind": "bent", "width_m": 0.06, "shift_m": 0.02, "length_m": 0.2,
         "bend_start_m": 0.05, "bend_end_m": 0.12},
    ],
    "feed": {"batches": 4, "count": 12},
}  # fmt: skip


@pytest.fixture(scope="module")
def four_chutes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three seed replicates of four small chutes: a sweep folder with its report."""
    out = tmp_path_factory.mktemp("browser") / "sweep"
    spec = sw.from_dict({"name": "four", "base": FOUR, "replicates": 3})
    assert sw.run_sweep(spec, out, workers=2, progress=False).complete == 3
    report.write_report(out)
    return out


def layout(page: Path, width: int, shot: Path | None = None) -> dict:
    """The page's own measure of its layout in a ``width`` px wide window."""
    probe = page.with_name(page.stem + "_probe.html")
    probe.write_text(page.read_text().replace("</body>", MEASURE + "</body>"))
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={width},1000", "--virtual-time-budget=10000"]  # fmt: skip
    dom = subprocess.run(
        [*cmd, "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=120
    ).stdout
    probe.unlink()
    found = re.search(r'<pre id="layout">(.*?)</pre>', dom, re.S)
    assert found, f"Chromium gave no layout for {page}"
    if shot is not None:
        subprocess.run(
            [*cmd[:-1], f"--window-size={width},4000", f"--screenshot={shot}", page.as_uri()],
            capture_output=True, timeout=120, check=True,
        )  # fmt: skip
        assert shot.stat().st_size > 10_000
        artifacts = os.environ.get("CHUTE_ARTIFACTS")
        if artifacts:
            Path(artifacts).mkdir(parents=True, exist_ok=True)
            shutil.copy(shot, Path(artifacts) / shot.name)
    return json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))


@pytest.mark.parametrize("width", [1280, 800, 420])
def test_nothing_overflows_and_every_image_fits_its_column(four_chutes: Path, width: int) -> None:
    shot = four_chutes / f"report_screenshot_{width}.png" if width == 1280 else None
    got = layout(four_chutes / "report.html", width, shot)
    assert got["scrollWidth"] <= got["clientWidth"], got["wide"]
    assert not got["wide"], got["wide"]
    images = got["images"]
    assert len(images) >= 6  # yield loss, box counts, four line scans
    for im in images:
        assert im["natural"] > 0, f"{im['alt']} did not load"
        assert 0 < im["width"] <= im["parent"] + 0.5, im
        # a chart is shown at least as wide as its column allows or as it was drawn
        assert im["width"] >= min(im["natural"], im["parent"]) - 0.5, im


def test_line_scans_are_a_grid_of_equal_images_not_thumbnails(four_chutes: Path) -> None:
    got = layout(four_chutes / "report.html", 1280)
    scans = [im for im in got["images"] if im["inRow"]]
    assert len(scans) == 4  # one per chute, first replicate
    widths = {round(im["width"]) for im in scans}
    assert len(widths) == 1, scans  # the fourth does not stretch to a row of its own
    assert min(widths) >= 400, scans  # readable, not thumbnails
    assert len({round(im["top"]) for im in scans}) == 2  # two rows of two


def test_a_single_run_report_reads_well(four_chutes: Path) -> None:
    run = next((four_chutes / "runs").iterdir())
    page = report.write_report(run, four_chutes / "single.html")
    text = page.read_text()
    assert "1 runs" not in text and "1 run, complete" in text
    assert "no confidence intervals" in text and "95% CI" not in text.split("<h2>")[0]
    got = layout(page, 1280, four_chutes / "single_screenshot.png")
    assert got["scrollWidth"] <= got["clientWidth"], got["wide"]
