"""The campaign's progress counts in the unit it counts (issue 25 item 5): a tune's line says trials/min,
a sweep's runs/min."""

from __future__ import annotations

import os
import sys

import pytest

from rig.campaign.progress import CampaignProgress


@pytest.mark.parametrize("label", ["trials", "runs"])
def test_the_plain_line_names_its_unit(label, capsys):
    bar = CampaignProgress(4, label=label, every=2)
    for _ in range(4):
        bar.update(failed=False)
    bar.close()
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and lines[-1].startswith(f"{label}: 4/4 done, 0 failed, ")
    assert all(line.endswith(f" {label}/min") for line in lines)


def test_the_terminal_bar_names_its_unit(monkeypatch):
    """On a terminal (a pty here) the rich bar's rate column says trials/min for a tune."""
    pytest.importorskip("rich")
    from rich.progress import TextColumn

    main, other = os.openpty()
    with os.fdopen(other, "w") as tty:
        monkeypatch.setattr(sys, "stderr", tty)
        bar = CampaignProgress(3, label="trials")
        try:
            formats = [c.text_format for c in bar._bar.columns if isinstance(c, TextColumn)]
        finally:
            bar.close()
    os.close(main)
    assert "{task.fields[rate]:.1f} trials/min" in formats and not any("runs" in f for f in formats)
