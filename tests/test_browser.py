"""The HTML pages in a real headless browser (Debian's Chromium through Playwright): no
console error, no network request, the robot on screen, the slider moves it. Skipped, with
the reason, only when Chromium or Playwright is not installed."""

import pytest

from robotfb import simulate
from robotfb.view.browser import check_page, chromium

pytestmark = pytest.mark.skipif(
    chromium() is None, reason="no Chromium (apt-get install chromium) or no playwright"
)


@pytest.fixture(scope="module")
def npz(tmp_path_factory):
    p = tmp_path_factory.mktemp("browser") / "run.npz"
    simulate({"simulation": {"duration": 2.0}}).save(p)  # 101 frames
    return p


def test_view_in_a_report_page_in_chromium(npz, tmp_path):
    from robotfb.sim.result import SimResult
    from robotfb.view.report import _view, page

    # the report's page with its 3-D view section (the figures are checked in test_plots)
    out = tmp_path / "r.html"
    out.write_text(page("robotfb run: test", [("3-D view", _view(SimResult.load(npz)))]))
    seen = check_page(out, tmp_path / "r.png", full_page=True)
    assert seen.console_errors == [] and seen.requests == []
    assert seen.title == "robotfb run: test"
    # the 3-D view (in an iframe, the page robotfb animate writes): the robot's pixels are
    # those that change when it alone is hidden; planar2's two thin links are about 1 %
    assert seen.slider_changes_pose is True and seen.scene_fraction > 0.002
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_the_check_sees_requests_and_errors(tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><img src="http://127.0.0.1:9/x.png">'
                   '<script>console.error("boom")</script></body></html>')  # fmt: skip
    seen = check_page(bad)
    assert seen.requests == ["http://127.0.0.1:9/x.png"]
    assert "boom" in seen.console_errors and seen.slider_changes_pose is None
