"""What decides the paper experiments' outcomes, as the providers measure it for the report
(issue 18, item 4), by hand: experiment 1's cases drawn, retrieved and mapped (ours);
experiment 2's source stop, the velocity weight's effect on coverage, the reused cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tlharl.cbr.casebase import CaseBase
from tlharl.envs.acrobot.build import discretiser_of
from tlharl.envs.acrobot.build import make_kernel as make_acrobot
from tlharl.paper import acrobot_humanoid as ah
from tlharl.paper import soccer_kilobot as sk
from tlharl.transfer.heuristic import CaseBasedHeuristic
from tlharl.transfer.mapping import ActionMapping

# ----------------------------------------------------------------------------- experiment 2


def _acrobot_options(weight: float) -> dict:
    options = ah._options({"velocity_weight": weight})
    options.pop("joint")
    return options


def test_the_velocity_weight_multiplies_squared_differences_and_decides_reuse():
    """d = sqrt(dφ1² + dθ2² + w (dθ̇1² + dθ̇2²)): at w = 0.01 a velocity difference counts
    at 0.1 of an angle's, so a posture at angular distance 0 from a case moving at 5.59 rad/s
    is at d = 0.559, beyond the default radius of half a (φ1, θ2) cell's diagonal
    (0.5 * hypot(2π/10, 2π/10) = 0.444): not reused; at w = 0 it is (d = 0)."""
    source = make_acrobot(task="balance")
    sim = ah.similarity(source, _acrobot_options(0.01))
    radius = 0.5 * math.hypot(2 * math.pi / 10, 2 * math.pi / 10)
    assert sim.threshold == pytest.approx(1 / (1 + radius))
    assert sim.weights.tolist() == [1.0, 1.0, 0.01, 0.01]
    case = np.array([[0.0, -0.6, 5.59, 0.0]])
    posture = np.array([[0.0, -0.6, 0.0, 0.0]])
    d = float(np.linalg.norm(sim.transform(posture) - sim.transform(case)))
    assert d == pytest.approx(0.1 * 5.59)  # not 0.01 * 5.59: the weight is not a tie-breaker
    assert 1 / (1 + d) < sim.threshold
    flat = ah.similarity(source, _acrobot_options(0.0))
    assert float(np.linalg.norm(flat.transform(posture) - flat.transform(case))) == 0.0


def _acrobot_cases() -> CaseBase:
    """Four cases (φ1, θ2, θ̇1, θ̇2) with their Acrobot cells: moving, at rest, moving fast,
    and one in the upright-at-rest cell (θ1 = φ1 + π)."""
    source = make_acrobot(task="balance")
    disc = discretiser_of(source)
    problems = np.array(
        [
            [0.0, 0.35, 2.79, 0.0],  # c0: moving (θ̇1 two bins from rest)
            [0.63, 0.0, 0.0, 0.0],  # c1: at rest
            [0.0, -0.6, 5.59, 0.0],  # c2: moving fast
            [0.0, 0.0, 0.0, 0.0],  # c3: the upright-at-rest cell
        ]
    )
    cells = [int(disc(np.array([p[0] + math.pi, *p[1:]]))) for p in problems]
    return CaseBase(
        problems,
        np.array([2, 0, 1, 1]),
        3,
        feature_names=[
            f"{n} [{u}]" for n, u in zip(ah.SOURCE_FEATURES, ah.SOURCE_UNITS, strict=True)
        ],
        source_states=np.array(cells),
        action_names=source.action_names,
    )


def test_reuse_facts_by_hand():
    options = _acrobot_options(0.01)
    cb = _acrobot_cases()
    source = make_acrobot(task="balance")
    heuristic = CaseBasedHeuristic(
        cb,
        ah.state_mapping("hip"),
        ActionMapping(3, 7, [0, 3, 6]),
        ah.similarity(source, options),
    )
    # Hip: (leg tilt, torso tilt relative to the leg, body tilt) -> (φ1, θ2, 0, 0)
    tilts = np.array(
        [
            [0.0, 0.35, 0.1],  # c0 at d = 0.279 (c3 at 0.35): reused
            [0.63, 0.05, 0.2],  # c1 at d = 0.05: reused
            [-1.5, 0.0, 0.3],  # nothing within 0.444, whatever the weight
            [0.0, -0.6, 0.4],  # c2 at d = 0.559 with the weight (none), 0 without
        ]
    )
    found = heuristic.evaluate(tilts)
    assert found.case.tolist() == [0, 1, -1, -1]
    summary = {
        "source_episodes": 36000,
        "stop_rule": "plateau",
        "stopped_by": "plateau",
        "plateau_at_episode": 36000,
        "source_steps_at_9000": 556.06,
        "source_steps_last_500": 262.44,
    }
    out = ah.reuse_facts(heuristic, found, options, summary, tilts)
    assert out["facts"] == [
        ["source run", "36,000 episodes, stop rule plateau (stopped by plateau)"],
        ["plateau rule fired at", "episode 36,000"],
        ["source mean steps, 500 episodes up to the paper's 9,000th", "556.1"],
        ["source mean steps, last 500 episodes", "262.4"],
        [
            "postures with a suggestion (velocity weight 0.01: velocities count at 0.1 of "
            "the angles)",
            "50.0%",
        ],
        ["postures with a suggestion, angles only (weight 0)", "75.0%"],
        ["distinct Acrobot cases reused / in the case base", "2 / 4"],
        ["reused cases at rest (both velocity bins the middle one)", "1 of 2"],
        [
            "cases in the upright-at-rest Acrobot cell (inside the goal region, which ends an "
            "episode, so never left with an action)",
            "1",
        ],
    ]
    (table,) = out["tables"]
    assert table["rows"] == [
        ["+0.00, +0.35, +2.79, +0.00", "1", "no", "torque +1"],
        ["+0.63, +0.00, +0.00, +0.00", "1", "yes", "torque -1"],
    ]
    short = {"source_episodes": 3000, "source_steps_last_500": 839.2}
    facts = dict(map(tuple, ah.reuse_facts(heuristic, found, options, short, tilts)["facts"]))
    assert facts["source run"] == "3,000 episodes, stop rule cap (stopped by cap)"
    assert facts["plateau rule fired at"] == "not within the run"
    assert facts["source mean steps, 500 episodes up to the paper's 9,000th"] == "not reached"


# ----------------------------------------------------------------------------- experiment 1


def test_case_facts_by_hand():
    """The projection's disagreement, the distinct problems, the cases drawn per action,
    which are ever retrieved, and the action mapping, said to be ours."""
    cb = CaseBase(
        np.array([[0.5, 1.0], [0.5, 3.0], [0.5, 14.5]]),
        np.array([1, 2, 0]),
        3,
        feature_names=[f"{name} [m]" for name in sk.SOURCE_FEATURES],
        action_names=("hold", "pass", "shoot"),
    )
    options = {"action_map": {"hold": "stay", "pass": "turn_left", "shoot": "forward"}}
    target_names = ("stay", "forward", "turn_right", "turn_left")
    heuristic = CaseBasedHeuristic(
        cb,
        sk.state_mapping(),
        ActionMapping(3, 4, [0, 3, 1]),
        sk.similarity(0.5),
    )

    class Found:  # five Kilobot states: two retrieve case 0, one case 1, none case 2
        case = np.array([0, 1, -1, 0, -1])

    summary = {
        "source_states": 225,
        "source_states_visited": 167,
        "distinct_problems": 15,
        "projection_disagrees": 103,
    }
    out = sk.case_facts(heuristic, cb, Found(), summary, options, target_names)
    assert out["facts"] == [
        ["soccer states / distinct (ball, opponent) problems they project onto", "225 / 15"],
        [
            "visited soccer states whose own greedy action differs from their problem's",
            "103 of 167 (62%)",
        ],
        ["cases drawn (of the visited problems)", "3: 1 hold, 1 pass, 1 shoot"],
        ["cases ever retrieved on the Kilobot", "2 of 3"],
        [
            "action mapping (ours; the paper gives none)",
            "hold -> stay, pass -> turn_left, shoot -> forward",
        ],
    ]
    assert out["tables"][0]["rows"] == [
        ["0.50, 1.00", "pass", "turn_left", "2"],
        ["0.50, 3.00", "shoot", "forward", "1"],
        ["0.50, 14.50", "hold", "stay", "0"],
    ]


# ----------------------------------------------------------------------------- simulation


@pytest.mark.parametrize(
    "name", ["soccer-kilobot", "soccer-kilobot-rewards", "acrobot-humanoid", "lambda-sweep"]
)
def test_every_paper_experiment_says_it_simulates_the_robots_as_a_departure(name):
    """A simulator in place of the paper's real robots is a departure from the paper, not
    "as the paper": the modelling-choices table says so, and what it leaves untested."""
    from tlharl.experiments.presets import get_preset
    from tlharl.report.document import SIMULATED_TOPIC
    from tlharl.report.sections import choices_blocks

    spec = get_preset(name)
    assert spec.claims  # a paper experiment
    (sim,) = [c for c in spec.choices if c["topic"].startswith(SIMULATED_TOPIC)]
    assert sim["deviation"] is True and "Not tested here" in sim["rationale"]
    exp = type("E", (), {"choices": spec.choices})()
    rows = choices_blocks(exp)[-1][2]
    (row,) = [r for r in rows if r[0] == sim["topic"]]
    assert row[3] == "our deviation from the paper"


def test_the_source_task_choice_states_the_acrobot_options_the_source_runs_with():
    """Experiment 2's modelling-choices table gives the source task's goal region, step
    cap, control period and grid as the Acrobot's balance task has them (finding 1: none
    of them was in the report), and says which target postures reuse which cells."""
    from tlharl.envs.acrobot.options import AcrobotOptions
    from tlharl.experiments.presets import get_preset

    o = AcrobotOptions.from_options("balance")
    choices = {c["topic"]: c for c in get_preset("acrobot-humanoid").choices}
    here = choices["source task (Acrobot balance)"]["here"]
    bins = " x ".join(str(b) for b in o.resolved("bins"))
    v1, v2 = (round(r / math.pi) for r in o.resolved("velocity_range"))
    for piece in (
        f"link 1 within {o.goal_theta1_tol:g} rad of the upright line",
        f"elbow within {o.goal_theta2_tol:g} rad",
        f"|dtheta1| < {o.goal_dtheta1_tol:g} rad/s, |dtheta2| < {o.goal_dtheta2_tol:g} rad/s",
        f"{o.resolved('max_steps'):,} steps at most",
        f"one action per {o.resolved('dt') * o.resolved('substeps'):g} s",
        f"grid {bins} (velocities over +-{v1} pi, +-{v2} pi rad/s)",
    ):
        assert piece in here, piece
    reuse = choices["which target postures reuse which source cells"]["here"]
    assert "Hip: (leg tilt, torso tilt relative to the leg, 0, 0)" in reuse
    assert "Ankle: (0, body tilt, 0, 0)" in reuse
    links = {j: [ln.to_dict() for ln in ah.state_mapping(j).links] for j in ah.JOINTS}
    assert [ln.get("target") for ln in links["hip"]] == [*ah.TARGET_FEATURES[:2], None, None]
    assert [ln.get("target") for ln in links["ankle"]] == [None, ah.TARGET_FEATURES[2], None, None]
