"""Issue 24 item 6: the report's storyboard figure has its whole title on the figure (it was cut off at the
left: one line of 85 characters over a figure of two keys, 4.6 inches wide)."""

from __future__ import annotations

import core
from core.files.exporters import read_run_folder
from core.files.exporters.report import pictures_figure
from core.files.scenario_file import scenario_from_data
from tests.core.checks.test_places import hi_ok


def test_the_storyboard_figure_title_lies_within_the_figure(tmp_path):
    doc = hi_ok(6, 6, 8.0)  # two groups of two keys each: the narrowest figure with a storyboard
    doc["duration"] = 35.0
    run = core.simulate(scenario_from_data(doc), duration=35.0)
    core.write_run(run, tmp_path / "run")
    fig = pictures_figure(read_run_folder(tmp_path / "run"))
    assert fig is not None
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle
    assert title is not None and "Storyboard" in title.get_text()
    box, page = title.get_window_extent(renderer), fig.bbox
    assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1, (box, page)
    for ax in fig.axes:  # and it covers no panel's title
        if ax.get_title():
            assert not box.overlaps(ax.title.get_window_extent(renderer)), ax.get_title()
