"""The FSM's Insert on a tilted hole: a wedged peg backs out and presses on at the plate's orientation,
and its depth counts from the plate's top where the peg dropped."""

from __future__ import annotations

import math

from peg_search.control import fsm as fsm_module
from peg_search.control.fsm import FsmConfig
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.trial import TrialConfig, TrialResult, TrialRunner, run_trial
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


def test_insert_counts_its_depth_from_the_plate_where_the_peg_dropped(monkeypatch):
    """15 mm down a 3 deg slope the plate's top lies some 1.1 mm below where the Approach found it:
    Insert's depth counts from the top the peg dropped from, and the truth agrees. Counted from the
    Approach's surface, the FSM reaches Finish 26.9 mm deep, short of the truth's 27 mm."""
    config = TrialConfig(method="belief", dr=0.015, theta=0.0, conditions=TILTED)
    runner = TrialRunner(config)
    while not runner.tick():
        pass
    result = runner.result()
    assert result.metrics.success, result.reason
    fsm = runner.fsm
    assert fsm._insert_top < fsm._z_contact - 0.0008  # the local top, not the Approach's
    monkeypatch.setattr(fsm_module, "LOCAL_SURFACE_TOLERANCE", math.inf)
    short = run_trial(config)
    assert not short.metrics.success
    assert "the FSM reached Finish but the peg is only" in short.reason


def test_a_level_plate_keeps_the_surface_the_approach_found():
    """On a level plate the heights before the drop agree with the Approach's surface to within the
    tolerance, so Insert counts from that surface (the stored trials' rows stay as they were)."""
    runner = TrialRunner(TrialConfig(method="belief", dr=0.012, theta=math.radians(100.0)))
    while not runner.tick():
        pass
    assert runner.result().metrics.success
    fsm = runner.fsm
    assert fsm._insert_top == fsm._z_contact
    assert abs(max(fsm._recent_heights) - fsm._z_contact) < fsm_module.LOCAL_SURFACE_TOLERANCE
