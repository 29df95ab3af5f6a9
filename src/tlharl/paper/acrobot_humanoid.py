"""Experiment 2 of the paper (section 5.2): Acrobot → humanoid stabilisation (Hip or Ankle).

Algorithm 3 on this pair of tasks:

1. **Source.** Q(λ) on the Acrobot's balance task (:mod:`tlharl.envs.acrobot.env`,
   from rest to the upright equilibrium; episodes of at most 20,000 steps). The
   paper says learning "stabilises around the 9,000th episode"; how long the
   source runs is ``stop_rule`` (:func:`learn_acrobot`):

   * ``"cap"`` (the headline, the paper's number): exactly
     ``source_episodes_cap`` episodes (9,000);
   * ``"plateau"``: until the source's own learning curve has stopped
     improving, ``source_episodes_cap`` being only a safety limit. The curve
     is the mean of the episode's steps over windows of ``plateau_window``
     episodes (2,000); a window *improves* when its mean is below the best
     earlier window's mean by more than its own standard error
     (SD / √window). Learning has plateaued after ``plateau_windows`` (3)
     consecutive windows that do not improve; the stop episode is the end
     of the last of them. (Our rule: the paper gives none.)

   Whatever the rule, three readings of stability are recorded each run
   (``acrobot-casebase.source.json``): ``plateau_at_episode``, the episode
   at which the plateau rule fires within the run (``None``: not within
   it), with ``plateau_curve`` (``[episode, mean, SE]`` per window); the
   **greedy-change share** per ``greedy_window`` episodes (the share of the
   window's visits in states whose greedy action, among the tried actions,
   changed in the window; ``greedy_change``); and the largest |ΔQ̂| test of
   :class:`tlharl.cbr.builders.Stabilisation` (``stabilised_at_episode``).
   The last two are records only: with constant α and ε neither falls to a
   threshold that could end a run (the greedy-change share is still
   0.3–0.6 after 40,000 episodes). Also stored: the source's learning
   curve per 100 episodes and its mean steps over the 500 episodes up to
   the paper's 9,000th (``source_steps_at_9000``), the reference point.
2. **Case base.** 500 cases sampled among the visited states, each with its
   best action (never the worst). A case's problem description is
   (φ1, θ2, θ̇1, θ̇2): the tilt of link 1 from the upright line
   (φ1 = θ1 − π wrapped to [−π, π), so upright is 0 and the grid's
   upright cell is centred on it), the elbow angle and the two velocities.
3. **Target.** TLHAQ(λ) (or TLHAQL) on the humanoid with H of Eq. 6 (η = 1)
   and the suggestions computed here, the case base applied to one joint.

**State mapping (humanoid posture → Acrobot problem), from the physics.**
Standing, the robot is an inverted chain pivoting about its ankle on a foot
held flat on the floor, as the upright Acrobot pivots about its base joint.
The joint the case base is applied to plays the part of the Acrobot's
actuated elbow; the Acrobot's link 1 stands for what lies between the floor
pivot and that joint, and link 2 for what lies above it:

* **Hip.** Link 1 is the leg, from the ankle to the hip: φ1 = the tilt of the
  ankle→hip line from vertical. Link 2 is the torso: θ2 = the torso's tilt
  minus the leg line's tilt (the elbow angle is the angle between the links).
* **Ankle.** Nothing lies between the floor and the ankle but the foot, held
  flat: φ1 = 0 (link 1 held upright). Link 2 is the whole body above the
  ankle, as one rigid link through its centre of mass: θ2 = the tilt of the
  ankle→centre-of-mass line.

Tilts are in radians, positive forward, from the same forward kinematics
and segment data as the humanoid's compiled model. The Acrobot is drawn in
the mirror view whose positive rotation is the robot's forward pitch (the
book dynamics are symmetric under that reflection, with the torque's sign
reflected too), so that a positive elbow torque turns link 2 forward
relative to link 1, as a positive hip or ankle step does.

**Velocities.** The humanoid's state has none: each posture is a static
equilibrium held by the servos, so θ̇1 = θ̇2 = 0. The paper's similarity is
"the difference between the joint angles in the two domains". **Our
deviation:** by default the velocities carry a weight ``w = 0.01`` in the
distance, d = √(Δφ1² + Δθ2² + w (Δθ̇1² + Δθ̇2²)). The weight multiplies
*squared* differences, so a velocity counts at √w = 0.1 of an angle: not a
tie-breaker but a term that decides coverage — a posture reuses a case only
if the case is nearly at rest too (a case moving at 5.6 rad/s is 0.56 away at
angular distance 0, beyond the default radius of 0.44), and with it about
22 % of the postures get a suggestion at the paper's 9,000 episodes, against
100 % without (the provider measures both, :func:`reuse_facts`).
``velocity_weight = 0`` is the literal, angles-only reading (preset
algorithms "… (angles only)"); with it, ties between cases at one angular
distance go to the lower case index.

**Action mapping.** Torque +1 / 0 / −1 on the elbow → +1° / no action / −1°
on the chosen joint (:func:`tlharl.envs.humanoid.action_index`).

**Similarity threshold.** A case is reused when the similarity 1/(1 + d)
reaches the threshold; the default is the similarity at half the diagonal
of one cell of the Acrobot's (φ1, θ2) grid, so a posture reuses a case of
its own cell or of a neighbouring one at most half a cell away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from tlharl.cbr.builders import Stabilisation, build_case_base
from tlharl.cbr.similarity import Similarity
from tlharl.envs.acrobot.build import discretiser_of
from tlharl.envs.acrobot.build import make_kernel as make_acrobot
from tlharl.envs.base import KernelSpec
from tlharl.envs.humanoid.encoding import action_index, decode
from tlharl.envs.humanoid.kernel import P_BODY, P_LIMIT
from tlharl.envs.resolve import require_kernel
from tlharl.learn import LearnerConfig, SessionResult
from tlharl.learn.metrics import METRICS
from tlharl.learn.session import Session
from tlharl.rng import mix_seed
from tlharl.transfer.artefacts import cached_case_base, write_json
from tlharl.transfer.heuristic import CaseBasedHeuristic
from tlharl.transfer.mapping import ActionMapping, FeatureLink, StateMapping
from tlharl.transfer.pipeline import SourceRun
from tlharl.validate import Options, option

JOINTS = ("hip", "ankle")
STOP_RULES = ("cap", "plateau")
#: The paper's source length ("stabilises around the 9,000th episode"), a reference point.
PAPER_SOURCE_EPISODES = 9000
SOURCE_FEATURES = ("link-1 tilt", "theta2", "dtheta1", "dtheta2")
SOURCE_UNITS = ("rad", "rad", "rad/s", "rad/s")
TARGET_FEATURES = ("leg tilt", "torso tilt relative to leg", "body tilt")


@dataclass(frozen=True)
class AcrobotCaseBaseOptions(Options):
    """The options of the Acrobot → humanoid case-base providers, each declared once."""

    joint: str = option("hip", "the humanoid joint the Acrobot's elbow maps to", choices=JOINTS)
    cases: int = option(500, "cases drawn from the source's visited states", low=1)
    source_alpha: float = option(0.1, "the source Q(λ)'s α", low=0.0, high=1.0, low_open=True)
    source_gamma: float = option(0.9, "the source Q(λ)'s γ", low=0.0, high=1.0)
    source_epsilon: float = option(0.15, "the source Q(λ)'s ε", low=0.0, high=1.0)
    source_lam: float = option(0.3, "the source Q(λ)'s λ", low=0.0, high=1.0)
    source_episodes_cap: int = option(9000, "most source episodes", low=1)
    stability_window: int = option(100, "consecutive quiet episodes of a stable source", low=1)
    stability_tol: float = option(
        1e-3, "tolerance on the per-episode max |ΔQ| of a quiet episode", low=0.0
    )
    greedy_window: int = option(
        500, "episodes between greedy-policy comparisons", low=1, high=10**6
    )
    stop_rule: str = option(
        "cap",
        "'cap': exactly source_episodes_cap episodes (the paper's "
        "9,000); 'plateau': until the source's learning curve plateaus",
        choices=STOP_RULES,
    )
    plateau_window: int = option(
        2000, "source episodes per window of the plateau rule", low=2, high=10**6
    )
    plateau_windows: int = option(
        3,
        "windows in a row not better than the best earlier one by "
        "their standard error, for a plateau",
        low=1,
        high=1000,
    )
    velocity_weight: float = option(0.01, "weight of the velocities in the case distance", low=0.0)
    angle_scale: float = option(1.0, "scale of the mapped angles")
    threshold: float | None = option(
        None,
        "similarity threshold; default the similarity at half the diagonal of one "
        "(φ1, θ2) cell of the Acrobot's grid",
        kind="real",
        low=0.0,
        high=1.0,
    )
    acrobot_options: dict = option({}, "options of the source Acrobot (its balance task)")


def _options(options: dict[str, Any]) -> dict[str, Any]:
    return AcrobotCaseBaseOptions.from_mapping(options).as_dict()


def _rotate(phi: np.ndarray, x: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A point (x, z) of a body pitched by ``phi`` (the humanoid's convention)."""
    c, s = np.cos(phi), np.sin(phi)
    return x * c + z * s, -x * s + z * c


def posture_points(params: np.ndarray, states: np.ndarray) -> dict[str, np.ndarray]:
    """World (x, z) [m] of the ankle, the hip, the torso's centre of mass and the
    whole body's centre of mass, each ``(n, 2)``, for an array of humanoid states.

    The forward kinematics of :func:`tlharl.envs.humanoid.posture_com`,
    vectorised over states: segment origins, centres of mass and masses from
    the kernel's ``params``.
    """
    limit = int(params[P_LIMIT])
    hip, knee, ankle = (
        np.radians(np.asarray(v, dtype=np.float64)) for v in decode(np.asarray(states), limit)
    )
    body = [params[P_BODY + 5 * i : P_BODY + 5 * i + 5] for i in range(4)]
    pitch = [np.zeros_like(hip), ankle, ankle + knee, ankle + knee + hip]
    origin = np.stack([np.full_like(hip, body[0][0]), np.full_like(hip, body[0][1])], axis=1)
    origins, coms = [], []
    for i in range(4):
        if i > 0:  # the joint sits in the parent's frame
            origin = origin + np.stack(_rotate(pitch[i - 1], body[i][0], body[i][1]), axis=1)
        origins.append(origin)
        coms.append(origin + np.stack(_rotate(pitch[i], body[i][2], body[i][3]), axis=1))
    masses = np.array([b[4] for b in body])
    whole = sum(m * c for m, c in zip(masses, coms, strict=True)) / masses.sum()
    return {"ankle": origins[1], "hip": origins[3], "torso_com": coms[3], "com": whole}


def _tilt(base: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """Tilt from vertical [rad], positive forward (+x), of the line base → tip."""
    return np.arctan2(tip[:, 0] - base[:, 0], tip[:, 1] - base[:, 1])


def posture_tilts(params: np.ndarray, states: np.ndarray) -> np.ndarray:
    """(n, 3) tilts [rad] of each humanoid state, in the order of :data:`TARGET_FEATURES`:
    the ankle→hip line (the leg), the hip→torso-COM line relative to the leg,
    and the ankle→whole-body-COM line (the body above the ankle)."""
    p = posture_points(params, states)
    leg = _tilt(p["ankle"], p["hip"])
    torso = _tilt(p["hip"], p["torso_com"])
    return np.stack([leg, torso - leg, _tilt(p["ankle"], p["com"])], axis=1)


def state_mapping(joint: str, angle_scale: float = 1.0) -> StateMapping:
    """The humanoid tilts → Acrobot (φ1, θ2, θ̇1, θ̇2) for the Hip or the Ankle.

    ``angle_scale`` multiplies the mapped angles (1: the angles compared as
    they are, the paper's "difference between the joint angles").
    """
    k = angle_scale
    if joint == "hip":
        links = [
            FeatureLink("link-1 tilt", "leg tilt", scale=k),
            FeatureLink("theta2", "torso tilt relative to leg", scale=k),
        ]
    else:
        links = [FeatureLink("link-1 tilt", value=0.0), FeatureLink("theta2", "body tilt", scale=k)]
    links += [FeatureLink("dtheta1", value=0.0), FeatureLink("dtheta2", value=0.0)]
    return StateMapping(SOURCE_FEATURES, TARGET_FEATURES, links)


def action_mapping(source: KernelSpec, joint: str) -> ActionMapping:
    """Elbow torque −1 / 0 / +1 → −1° / none / +1° on ``joint``."""
    torques = [round(float(name.split()[-1])) for name in source.action_names]
    table = [action_index(joint, t) for t in torques]
    return ActionMapping(source.n_actions, 7, table)


def _acrobot_problem(kernel: KernelSpec):
    def problem(states: np.ndarray) -> np.ndarray:
        f = np.array(kernel.features(states), dtype=np.float64)
        f[:, 0] = np.mod(f[:, 0], 2 * math.pi) - math.pi  # φ1 = θ1 − π wrapped to [−π, π)
        return f

    return problem


def _greedy(q: np.ndarray, visits: np.ndarray) -> np.ndarray:
    """Greedy action per state among the tried actions (lowest index among ties)."""
    return np.argmax(np.where(visits > 0, q, -np.inf), axis=1)


class Plateau:
    """The plateau rule of the module docstring, fed one window of episode steps at a time.

    ``update(steps)`` returns True once ``windows`` consecutive windows failed to improve
    on the best earlier window's mean by more than their own standard error; ``curve``
    holds ``[episode, mean, SE]`` per window and ``fired_at`` the episode it fired at.
    """

    def __init__(self, windows: int) -> None:
        self.windows = windows
        self.best = math.inf
        self.flat = 0
        self.episodes = 0
        self.curve: list[list[float]] = []
        self.fired_at: int | None = None

    def update(self, steps: np.ndarray) -> bool:
        x = np.asarray(steps, dtype=np.float64)
        self.episodes += x.size
        mean = float(x.mean())
        se = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
        self.curve.append([self.episodes, mean, se])
        if self.best - mean > se:
            self.best, self.flat = mean, 0
        elif len(self.curve) > 1:
            self.flat += 1
        if self.fired_at is None and self.flat >= self.windows:
            self.fired_at = self.episodes
        return self.fired_at is not None


def learn_acrobot(
    source: KernelSpec, config: LearnerConfig, options: dict[str, Any], seed: int
) -> tuple[SourceRun, dict[str, Any]]:
    """Step 1: Q(λ) on the Acrobot, one session (seed ``mix_seed(seed, 1)``, as
    :func:`tlharl.transfer.pipeline.learn_source`), run in chunks so that the records of
    the module docstring can be kept: ``source_episodes_cap`` episodes (``stop_rule =
    "cap"``) or until the plateau rule fires (``"plateau"``, the cap a safety limit).

    Returns the run and its record (``stop_rule``, ``stopped_at_episode`` (1-based),
    ``stopped_by`` (``"cap"`` or ``"plateau"``), ``plateau_at_episode``,
    ``plateau_curve``, ``greedy_change``: ``[episode, share]`` per greedy window,
    ``stabilised_at_episode``: the |ΔQ̂| test's episode or ``None``)."""
    stab = Stabilisation(
        window=options["stability_window"],
        tol=options["stability_tol"],
        cap=options["source_episodes_cap"],
    )
    session_seed_ = mix_seed(seed, 1)
    session = Session(source, config, session_seed_)
    greedy_w, plateau_w = options["greedy_window"], options["plateau_window"]
    chunk = math.gcd(greedy_w, plateau_w)
    cap, rule = options["source_episodes_cap"], options["stop_rule"]
    plateau = Plateau(options["plateau_windows"])
    parts: list[dict[str, np.ndarray]] = []
    changes: list[list[float]] = []
    done, since_plateau = 0, 0
    greedy_before = _greedy(session.q, session.visits)
    visits_before = session.visits.sum(axis=1)
    while done < cap:
        n = min(chunk, cap - done)
        parts.append(session.run(n))
        done += n
        since_plateau += n
        if done % greedy_w == 0 or done == cap:
            window_visits = session.visits.sum(axis=1) - visits_before
            changed = _greedy(session.q, session.visits) != greedy_before
            changes.append(
                [done, float((window_visits * changed).sum() / max(1, window_visits.sum()))]
            )
            greedy_before = _greedy(session.q, session.visits)
            visits_before = session.visits.sum(axis=1)
        if since_plateau == plateau_w:
            recent = np.concatenate([p["steps"] for p in parts])[-plateau_w:]
            since_plateau = 0
            if plateau.update(recent) and rule == "plateau":
                break
    metrics = {name: np.concatenate([p[name] for p in parts]) for name in METRICS}
    stable = stab.first_stable(metrics["max_delta_q"])
    run = SourceRun(
        SessionResult(metrics=metrics, q=session.q, seed=session_seed_, visits=session.visits),
        stable,
    )
    stopped_by = "plateau" if rule == "plateau" and plateau.fired_at == done else "cap"
    return run, {
        "stop_rule": rule,
        "stopped_at_episode": done,
        "stopped_by": stopped_by,
        "plateau_at_episode": plateau.fired_at,
        "plateau_curve": plateau.curve,
        "greedy_change": changes,
        "stabilised_at_episode": stable,
    }


def acrobot_case_base(options: dict[str, Any], seed: int):
    """Steps 1–2 of Algorithm 3 on the Acrobot; returns ``(case base, summary)``."""
    source = make_acrobot(task="balance", **options["acrobot_options"])
    config = LearnerConfig(
        algo="qlambda",
        alpha=options["source_alpha"],
        gamma=options["source_gamma"],
        epsilon=options["source_epsilon"],
        lam=options["source_lam"],
    )
    run, criteria = learn_acrobot(source, config, options, seed)
    case_base = build_case_base(
        run.result.q,
        _acrobot_problem(source),
        options["cases"],
        seed=seed,
        strategy="visited",
        tried=run.result.visits,
        feature_names=[f"{n} [{u}]" for n, u in zip(SOURCE_FEATURES, SOURCE_UNITS, strict=True)],
        action_names=source.action_names,
        metadata={
            "source_env": "tlharl/Acrobot-v0",
            "source_task": "balance",
            "source_algo": "qlambda",
        },
    )
    m = run.result.metrics
    tail = max(1, len(m["steps"]) // 10)
    block = 100
    summary = {
        "source_episodes": len(m["steps"]),
        **criteria,
        "source_steps_first_10pct": float(m["steps"][:tail].mean()),
        "source_steps_last_10pct": float(m["steps"][-tail:].mean()),
        "source_goal_rate_last_10pct": float(m["goals"][-tail:].mean()),
        "source_steps_at_9000": (
            float(m["steps"][PAPER_SOURCE_EPISODES - 500 : PAPER_SOURCE_EPISODES].mean())
            if len(m["steps"]) >= PAPER_SOURCE_EPISODES
            else None
        ),
        "source_steps_last_500": float(m["steps"][-500:].mean()),
        "learning_curve": {
            "block_episodes": block,
            "mean_steps": [
                float(m["steps"][i : i + block].mean()) for i in range(0, len(m["steps"]), block)
            ],
            "goal_rate": [
                float(m["goals"][i : i + block].mean()) for i in range(0, len(m["goals"]), block)
            ],
        },
    }
    return case_base, summary


def similarity(source: KernelSpec, options: dict[str, Any]) -> Similarity:
    """Weighted Euclidean distance (velocities weighted ``velocity_weight``), with the
    default threshold at half the diagonal of one (φ1, θ2) cell."""
    w = float(options["velocity_weight"])
    threshold = options["threshold"]
    if threshold is None:
        widths = discretiser_of(source).bin_widths()[:2]
        threshold = 1.0 / (1.0 + 0.5 * float(np.hypot(*widths)))
    return Similarity(threshold, weights=(1.0, 1.0, w, w))


def acrobot_heuristic(
    options: dict[str, Any], seed: int, workdir: Path, joint: str
) -> tuple[CaseBasedHeuristic, dict[str, Any]]:
    """Algorithm 3's heuristic for the humanoid's ``joint``: the Acrobot case base (built
    once per recipe and stored in ``workdir``) with the paper's mappings and similarity.

    ``options`` are checked ones (:func:`_options`, without ``joint``); the threshold,
    velocity weight and angle scale are not part of the recipe, so the Hip, the Ankle and
    every similarity reading share one source run. Returns the heuristic and the source
    run's summary.
    """
    recipe = {
        k: v for k, v in options.items() if k not in ("threshold", "velocity_weight", "angle_scale")
    }
    case_base, summary = cached_case_base(
        workdir,
        "acrobot-casebase",
        {"options": recipe, "seed": seed},
        lambda: acrobot_case_base(options, seed),
    )
    source = make_acrobot(task="balance", **options["acrobot_options"])
    heuristic = CaseBasedHeuristic(
        case_base,
        state_mapping(joint, options["angle_scale"]),
        action_mapping(source, joint),
        similarity(source, options),
    )
    return heuristic, summary


def casebase_provider(env: gym.Env, options: dict, seed: int, workdir: Path) -> np.ndarray:
    """Heuristic provider ``casebase-acrobot``: TLHAQ(λ)'s suggestions for the humanoid."""
    from tlharl.paper.controls import write_diagnostics

    kernel = require_kernel(env, "casebase-acrobot")
    options = _options(options)
    joint = options.pop("joint")
    heuristic, summary = acrobot_heuristic(options, seed, workdir, joint)
    found = heuristic.evaluate(posture_tilts(kernel.params, np.arange(kernel.n_states)))
    write_json(
        Path(workdir) / f"acrobot-humanoid-{joint}-mapping.json",
        {
            "joint": joint,
            "state_mapping": heuristic.state_mapping.to_dict(),
            "action_mapping": heuristic.action_mapping.to_dict(),
            "similarity": heuristic.similarity.to_dict(),
            "coverage": float(np.mean(found.suggested >= 0)),
            "source": summary,
        },
    )
    write_diagnostics(
        workdir,
        kernel,
        found.suggested,
        "transfer",
        joint=joint,
        source={k: v for k, v in summary.items() if k != "recipe"},
        **reuse_facts(
            heuristic,
            found,
            options,
            summary,
            posture_tilts(kernel.params, np.arange(kernel.n_states)),
        ),
    )
    return found.suggested


def reuse_facts(
    heuristic: CaseBasedHeuristic,
    found: Any,
    options: dict[str, Any],
    summary: dict[str, Any],
    tilts: np.ndarray,
) -> dict[str, Any]:
    """What decides experiment 2's outcome, measured (``facts`` and ``tables`` of the
    provider's diagnostics, shown in the report): the source's length and stop, the
    coverage with and without the velocity weight, the Acrobot cells the postures reuse
    and whether the upright-at-rest cell holds a case."""
    source = make_acrobot(task="balance", **options["acrobot_options"])
    disc = discretiser_of(source)
    cb = heuristic.case_base
    w = float(options["velocity_weight"])
    angles_only = CaseBasedHeuristic(
        cb,
        heuristic.state_mapping,
        heuristic.action_mapping,
        similarity(source, {**options, "velocity_weight": 0.0}),
    )
    coverage_angles = float(np.mean(angles_only.evaluate(tilts).suggested >= 0))
    upright = int(disc(np.array([math.pi, 0.0, 0.0, 0.0])))
    cells = disc.unravel(np.asarray(cb.source_states, dtype=np.int64))
    upright_cell = disc.unravel(np.array([upright]))[0]
    hit = found.case >= 0
    used, postures = np.unique(found.case[hit], return_counts=True)
    rest = cells[:, 2:] == upright_cell[2:]
    names = source.action_names
    order = np.argsort(-postures, kind="stable")
    problems = cb.problems
    rows = [
        [
            ", ".join(f"{v:+.2f}" for v in problems[c]),
            str(int(n)),
            "yes" if bool(rest[c].all()) else "no",
            str(names[int(cb.actions[c])]),
        ]
        for c, n in zip(used[order], postures[order], strict=True)
    ]
    facts = [
        [
            "source run",
            f"{summary['source_episodes']:,} episodes, stop rule "
            f"{summary.get('stop_rule', 'cap')} (stopped by "
            f"{summary.get('stopped_by', 'cap')})",
        ],
        [
            "plateau rule fired at",
            "not within the run"
            if summary.get("plateau_at_episode") is None
            else f"episode {summary['plateau_at_episode']:,}",
        ],
        [
            "source mean steps, 500 episodes up to the paper's 9,000th",
            "not reached"
            if summary.get("source_steps_at_9000") is None
            else f"{summary['source_steps_at_9000']:.1f}",
        ],
        ["source mean steps, last 500 episodes", f"{summary['source_steps_last_500']:.1f}"],
        [
            "postures with a suggestion (velocity weight "
            f"{w:g}: velocities count at {math.sqrt(w):g} of the angles)",
            f"{float(np.mean(found.suggested >= 0)):.1%}",
        ],
        ["postures with a suggestion, angles only (weight 0)", f"{coverage_angles:.1%}"],
        ["distinct Acrobot cases reused / in the case base", f"{used.size} / {len(cb)}"],
        [
            "reused cases at rest (both velocity bins the middle one)",
            f"{int(rest[used].all(axis=1).sum())} of {used.size}",
        ],
        [
            "cases in the upright-at-rest Acrobot cell (inside the goal region, which ends an "
            "episode, so never left with an action)",
            str(int(np.sum(np.asarray(cb.source_states) == upright))),
        ],
    ]
    return {
        "facts": facts,
        "tables": [
            {
                "title": "Which Acrobot cases the humanoid's postures reuse (most-used first)",
                "header": [
                    "case problem (φ1, θ2, θ̇1, θ̇2)",
                    "postures reusing it",
                    "case at rest",
                    "case action",
                ],
                "rows": rows[:12],
            }
        ],
    }


def hip_provider(env: gym.Env, options: dict, seed: int, workdir: Path) -> np.ndarray:
    """Provider ``casebase-acrobot-hip``: the Acrobot case base applied to the Hip."""
    return casebase_provider(env, {**options, "joint": "hip"}, seed, workdir)


def ankle_provider(env: gym.Env, options: dict, seed: int, workdir: Path) -> np.ndarray:
    """Provider ``casebase-acrobot-ankle``: the Acrobot case base applied to the Ankle."""
    return casebase_provider(env, {**options, "joint": "ankle"}, seed, workdir)
