"""The FSM's Insert on a tilted hole: a wedged peg backs out and presses on at the plate's orientation."""

from __future__ import annotations

import math

from peg_search.control.fsm import FsmConfig
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.trial import TrialConfig, TrialResult, run_trial
from peg_search.sim.config import WorldConditions

TILTED = Conditions(world=WorldConditions(hole_tilt=math.radians(3.0)))


def _trial(fsm: FsmConfig | None = None) -> TrialResult:
    config = TrialConfig(method="belief", dr=0.00667, theta=math.radians(-90.0), conditions=TILTED,
                         fsm=fsm or FsmConfig())  # fmt: skip
    return run_trial(config)


def test_a_peg_wedged_in_a_tilted_hole_backs_out_and_inserts_at_the_measured_orientation():
    """A hole tilted 3 deg: the level peg wedges some 20 mm deep; the back-out and belief's measured
    face orientation insert it. Without the back-out (a stall time past the Insert's timeout) it jams."""
    result = _trial()
    assert result.metrics.success, result.reason
    insert = next(t for t, state in result.log.timeline if state == "Insert")
    assert result.metrics.cycle_time_s - insert > 1.0, "it inserted only after a stall"
    jammed = _trial(FsmConfig(insert_stall_time=10.0))
    assert not jammed.metrics.success
    assert "jammed in Insert" in jammed.reason
