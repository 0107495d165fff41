"""rig plot on a damaged samples.csv: one line naming the file and the problem, exit 2 (issue 12, item 8)."""

import pytest

from rig.cli import main
from rig.experiment.row import columns
from rig.runlog import RunFolder

HEADER = ",".join(c.name for c in columns(3))
ROW = ",".join(["0.5"] * len(columns(3)))


@pytest.mark.parametrize(("body", "fragment"), [
    (f"{HEADER}\n{ROW}\n{ROW[:-4]}x,1\n{ROW}\n", "line 3 is not numeric"),
    (f"{HEADER}\n{ROW}\n0.5,0.5\n{ROW}\n", "line 3 has 2 fields"),
    ("", "empty, no header line"),
    ("a,b\n1,2\n3,4\n", "not a run's samples table: no column"),
    (b"\xff\xfe\x00binary", "not UTF-8 text"),
])
def test_a_bad_samples_file_is_one_line(tmp_path, capsys, body, fragment):
    path = tmp_path / RunFolder.SAMPLES
    path.write_bytes(body if isinstance(body, bytes) else body.encode())
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and fragment in err and str(path) in err, err
