"""The simulated DAQ's load cells: what makes the simulated sensor imperfect like a real one."""

from __future__ import annotations

from pydantic import Field

from .base import Section


class SimSensorConfig(Section):
    """Each of the 12 cells of Section 6 sits at a preload; it reads preload +- half the pair's force.

    A one-axis cell reads only compression (0..cell_range), so the pairs of Fig. 4 are mounted against a
    preload: F_A = P + F/2, F_B = P - F/2 keeps both cells in range for |F| up to 2 P.
    """

    preload: float = Field(7.35, ge=0, description="N, compression of each cell at zero load")
    noise_std: float = Field(0.005, ge=0, description="N, white noise per cell per sample")
    offset_std: float = Field(0.02, ge=0, description="N, spread of each cell's fixed offset (drawn once)")
