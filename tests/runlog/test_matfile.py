"""samples.mat written without scipy: savemat's own bytes for the same variables, and loadmat reads it."""

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from rig.experiment import row
from rig.runlog.export import matlab_name, write_mat
from rig.runlog.matfile import header

COLUMNS = row.columns(3)  # the run's own names and units: "N·m" and "µs" are not ASCII
NAMES = [c.name for c in COLUMNS] + ["2nd-col", "with space"]  # and names MATLAB would refuse
UNITS = [c.unit for c in COLUMNS] + ["", "m/s"]


def _reference(path, names, data, units):
    variables = {matlab_name(k): np.ascontiguousarray(data[:, j]) for j, k in enumerate(names)}
    if units:
        variables["units"] = np.array([f"{n}: {u}" for n, u in zip(names, units, strict=True)], dtype=object)
    savemat(path, variables, do_compression=False)


@pytest.mark.parametrize("rows", [0, 1, 7, 600])
@pytest.mark.parametrize("with_units", [True, False])
def test_the_bytes_are_savemats_after_the_header_text(tmp_path, rows, with_units):
    rng = np.random.default_rng(rows)
    data = rng.normal(size=(rows, len(NAMES))) * 10.0 ** rng.integers(-9, 9, size=(rows, len(NAMES)))
    if rows:
        data[0, :4] = [np.nan, -np.inf, -0.0, 5e-324]
    units = UNITS if with_units else ()
    write_mat(tmp_path / "own.mat", NAMES, data, units)
    _reference(tmp_path / "ref.mat", NAMES, data, units)
    own, ref = (tmp_path / "own.mat").read_bytes(), (tmp_path / "ref.mat").read_bytes()
    assert own[116:] == ref[116:]  # the first 116 bytes are text with the creation time
    assert own[:116].startswith(b"MATLAB 5.0 MAT-file Platform: ")


def test_loadmat_reads_each_column_and_the_units(tmp_path):
    data = np.arange(12.0).reshape(4, 3) / 7.0
    write_mat(tmp_path / "s.mat", ["t", "tau1", "compute_us"], data, ["s", "N·m", "µs"])
    mat = loadmat(tmp_path / "s.mat")
    for j, name in enumerate(["t", "tau1", "compute_us"]):
        assert mat[name].shape == (1, 4)
        np.testing.assert_array_equal(mat[name].ravel(), data[:, j])  # doubles written as they are
    assert [str(u[0]) for u in mat["units"].ravel()] == ["t: s", "tau1: N·m", "compute_us: µs"]


def test_the_header_is_128_bytes_little_endian_version_1():
    raw = header()
    assert len(raw) == 128 and raw[-4:] == b"\x00\x01IM"
