"""rig tare on the embedded simulated rig: the wrench at rest, the cells' fixed offsets through the
nominal map, is zero after the tare (within its noise), and the file keeps what it held."""

import numpy as np
import pytest
import yaml

from rig.calibration.tare import tare
from rig.cli import main
from rig.config import ConfigError
from rig.loading import load_config


@pytest.fixture
def cfg():
    return load_config()


def test_the_wrench_at_rest_is_zero_after_a_tare(cfg, tmp_path):
    out = tmp_path / "cal.yaml"
    first = tare(cfg, samples=300, out=str(out), backend="sim")
    noise = np.asarray(first.noise)
    # the cells' fixed offsets (plant.sensor.offset_std 0.02 N each) show as a wrench well above its noise
    assert np.abs(first.before[:3]).max() > 3 * noise[:3].max() / np.sqrt(300)
    tared = cfg.model_copy(update={"sensor": cfg.sensor.model_copy(update={"calibration": str(out)})})
    again = tare(tared, samples=1000, out=str(tmp_path / "cal2.yaml"), backend="sim")
    # the same simulated sensor (seed) sampled longer: its mean wrench under the new bias is zero within
    # four standard errors of each mean (the first 300 samples, the 1000 now)
    bound = 4 * noise * (1 / np.sqrt(300) + 1 / np.sqrt(1000))
    assert (np.abs(again.before) <= bound).all(), (again.before, bound)
    data = yaml.safe_load(out.read_text())
    assert set(data) == {"matrix", "bias", "note"} and "rig tare" in data["note"]


def test_tare_needs_a_file_to_write(cfg):
    with pytest.raises(ConfigError, match="sensor.calibration names no file: give --out FILE"):
        tare(cfg, backend="sim")
    assert main(["tare", "--backend", "sim"]) == 2
