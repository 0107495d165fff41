"""What a run writes beside the files it always writes (samples.bin, meta.yaml, metrics.json, stop.json,
robot.urdf): `run.outputs`, a list of

- csv: samples.csv, the record as text;
- mat: samples.mat, for MATLAB;
- trace: bus.log, every frame (candump -L), and catalogue.dbc to decode it;
- figures: Figures 9-12 (needs the plot extra), as `rig run --plot`.

`rig export RUN_DIR` makes samples.csv and samples.mat from the record later, so leaving them out loses
nothing but the time to write them. The default is what every run wrote before the choice existed.
"""

from __future__ import annotations

from typing import Literal

from pydantic import field_validator

from rig.names import DEFAULT_OUTPUTS, OUTPUTS

from .base import Section

Output = Literal[OUTPUTS]  # type: ignore[valid-type]  # the one list, in rig.names


class RunConfig(Section):
    outputs: tuple[Output, ...] = DEFAULT_OUTPUTS

    @field_validator("outputs")
    @classmethod
    def _once(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        twice = sorted({o for o in v if v.count(o) > 1})
        if twice:
            raise ValueError(f"{', '.join(twice)} named twice")
        return v
