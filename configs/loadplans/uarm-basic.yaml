# A load plan for the UARM sensor of Section 6 (d1 = d2 = 40 mm): masses hung from a loading fixture
# bolted to the sensor's tool flange. The fixture is turned so that gravity pulls along `direction` in the
# sensor frame of eqs. (15)-(26); `at_mm` is the point of the fixture where the hook hangs, in that frame.
# 36 fit steps: per direction 0.5 and 1.0 kg through the origin (forces) and 0.5 kg at +-40 mm on the two
# perpendicular axes (moments, ~40 % of the moment ranges of Table 1); 6 validation steps at 0.75 kg on a
# diagonal point, which no fit step uses.
name: uarm-basic
description: forces and moments along every axis, both signs, up to ~40 % of Table 1
capture:
  tare_samples: 1000       # 1 s at 1 kHz
  samples: 200             # per step
  steady_window: 100
  steady_threshold: 0.05   # N per channel; the simulated noise is ~0.007 N
  settle_timeout_s: 10.0
  adc_margin: 64           # counts from an ADC limit
steps:
  # pulling +X
  - {mass: 0.5, direction: +X}
  - {mass: 1.0, direction: +X}
  - {mass: 0.5, direction: +X, at_mm: [0, 40, 0]}
  - {mass: 0.5, direction: +X, at_mm: [0, -40, 0]}
  - {mass: 0.5, direction: +X, at_mm: [0, 0, 40]}
  - {mass: 0.5, direction: +X, at_mm: [0, 0, -40]}
  # pulling -X
  - {mass: 0.5, direction: -X}
  - {mass: 1.0, direction: -X}
  - {mass: 0.5, direction: -X, at_mm: [0, 40, 0]}
  - {mass: 0.5, direction: -X, at_mm: [0, -40, 0]}
  - {mass: 0.5, direction: -X, at_mm: [0, 0, 40]}
  - {mass: 0.5, direction: -X, at_mm: [0, 0, -40]}
  # pulling +Y
  - {mass: 0.5, direction: +Y}
  - {mass: 1.0, direction: +Y}
  - {mass: 0.5, direction: +Y, at_mm: [40, 0, 0]}
  - {mass: 0.5, direction: +Y, at_mm: [-40, 0, 0]}
  - {mass: 0.5, direction: +Y, at_mm: [0, 0, 40]}
  - {mass: 0.5, direction: +Y, at_mm: [0, 0, -40]}
  # pulling -Y
  - {mass: 0.5, direction: -Y}
  - {mass: 1.0, direction: -Y}
  - {mass: 0.5, direction: -Y, at_mm: [40, 0, 0]}
  - {mass: 0.5, direction: -Y, at_mm: [-40, 0, 0]}
  - {mass: 0.5, direction: -Y, at_mm: [0, 0, 40]}
  - {mass: 0.5, direction: -Y, at_mm: [0, 0, -40]}
  # pulling +Z
  - {mass: 0.5, direction: +Z}
  - {mass: 1.0, direction: +Z}
  - {mass: 0.5, direction: +Z, at_mm: [40, 0, 0]}
  - {mass: 0.5, direction: +Z, at_mm: [-40, 0, 0]}
  - {mass: 0.5, direction: +Z, at_mm: [0, 40, 0]}
  - {mass: 0.5, direction: +Z, at_mm: [0, -40, 0]}
  # pulling -Z
  - {mass: 0.5, direction: -Z}
  - {mass: 1.0, direction: -Z}
  - {mass: 0.5, direction: -Z, at_mm: [40, 0, 0]}
  - {mass: 0.5, direction: -Z, at_mm: [-40, 0, 0]}
  - {mass: 0.5, direction: -Z, at_mm: [0, 40, 0]}
  - {mass: 0.5, direction: -Z, at_mm: [0, -40, 0]}
  # validation: not used by the fit, only to judge it
  - {mass: 0.75, direction: +X, at_mm: [0, 30, 30], validation: true}
  - {mass: 0.75, direction: -X, at_mm: [0, 30, 30], validation: true}
  - {mass: 0.75, direction: +Y, at_mm: [30, 0, 30], validation: true}
  - {mass: 0.75, direction: -Y, at_mm: [30, 0, 30], validation: true}
  - {mass: 0.75, direction: +Z, at_mm: [30, 30, 0], validation: true}
  - {mass: 0.75, direction: -Z, at_mm: [30, 30, 0], validation: true}
