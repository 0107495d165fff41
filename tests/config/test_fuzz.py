"""The rule issue 12 leaves behind, enforced leaf by leaf: every leaf of configs/uarm.yaml mutated (NaN, +inf,
-inf, a wrong type, out of range, huge) is either refused with a ConfigError naming its key path, or runs
like a valid config: it ends with a StopReason (completed, or a named check), never a traceback, and the
simulated drives end braked, disabled and without torque.
bench/hardening.py counts the same for docs/safety.md.
"""

import importlib.util
from pathlib import Path

import pytest
import yaml

from rig.config import DEFAULT_CONFIG

_BENCH = Path(__file__).parents[2] / "bench" / "hardening.py"
_SPEC = importlib.util.spec_from_file_location("hardening", _BENCH)
hardening = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(hardening)  # the one mutation generator, shared with the measure

RAW = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
SECTIONS = sorted({path[0] for path in hardening.leaves(RAW)})
RUN_S = 0.02  # s each accepted mutation runs: start-up, configure, activate and 20 cycles


@pytest.mark.parametrize("section", SECTIONS)
def test_every_mutated_leaf_is_refused_by_key_path_or_runs_safely(section, tmp_path):
    bad, outcomes = [], {}
    for k, path in enumerate(p for p in hardening.leaves(RAW) if p[0] == section):
        if path[:2] == ("bus", "can") and path[-1] in ("interface", "channel"):
            continue  # the embedded sim's own bus: another name is another bus (the transport tests' part)
        for label, value in hardening.mutations(hardening._get(RAW, path)):
            channel = f"fuzz-{section}-{k}"
            outcome, text = hardening.try_config(RAW, path, value, tmp_path, RUN_S, channel)
            outcomes[outcome] = outcomes.get(outcome, 0) + 1
            if outcome not in ("refused", "ran"):
                bad.append(f"{hardening.dotted(path)} = {label}: {outcome}: {text[:300]}")
    assert not bad, "\n".join(bad)
    assert outcomes.get("refused", 0) > 0  # every section has something to refuse


def test_names_key_accepts_a_section_validator_and_refuses_another_key():
    path = ("joints", 1, "position_limits_deg", 0)
    assert hardening.names_key("x: joints.1: position_limits_deg must be", path)
    assert not hardening.names_key("x: safety.missing_cycles: ...", ("safety", "overrun_cycles"))
