"""``vreact calibrate`` on the job engine: the same summary on any number of workers, and
a run directory that resumes per throw."""

import json

from vreact.task.calibrate import JOURNAL, calibrate


def test_workers_give_the_same_calibration_and_a_rerun_resumes(tmp_path):
    one = calibrate("val", throws=6, seed=3, progress=False)
    out = tmp_path / "cal"
    two = calibrate("val", throws=6, seed=3, progress=False, workers=2, out=out)
    assert one == two
    lines = (out / JOURNAL).read_text().splitlines()
    assert sorted(json.loads(x)["throw"] for x in lines) == list(range(6))
    # killed after 4 throws: the rerun plays only the 2 missing ones, same summary
    (out / JOURNAL).write_text("".join(x + "\n" for x in lines[:4]))
    again = calibrate("val", throws=6, seed=3, progress=False, out=out)
    assert again == one and len((out / JOURNAL).read_text().splitlines()) == 6
    assert json.loads((out / "calibration.json").read_text()) == one
