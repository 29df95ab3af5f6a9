"""Controls (oracle / wrong), case-base variability (``sources``), roles, diagnostics and the
checks of the paper's experiments (projected soccer cases, the 64 mappings, the Acrobot's
stabilisation)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import tlharl  # noqa: F401 - registers the environments
from tlharl.envs.humanoid.encoding import action_index, encode
from tlharl.envs.humanoid.kernel import POSTURE_GOAL, posture_table, transition_table
from tlharl.envs.resolve import kernel_of, make_env, make_kernel
from tlharl.errors import ConfigError, SpecError
from tlharl.experiments.presets import get_preset, preset_text
from tlharl.experiments.provider_registry import compute_suggestions
from tlharl.experiments.results.read import read_results
from tlharl.experiments.runner import provider_seed, run_experiment
from tlharl.experiments.sections import MAX_SOURCES
from tlharl.experiments.spec import loads_spec
from tlharl.paper import controls, sensitivity
from tlharl.paper.soccer_kilobot import ACTIONS, projected_q
from tlharl.paper.suggestion_facts import table_diagnostics

CONTROL = "tlharl.paper.controls:control"


@pytest.fixture(scope="module")
def humanoid():
    return make_env("tlharl/HumanoidStabilization-v0")


# --------------------------------------------------------------------------- controls


def test_humanoid_oracle_walks_to_the_goal_and_wrong_hits_the_end_stop(humanoid, tmp_path):
    oracle = compute_suggestions(CONTROL, humanoid, {"policy": "oracle"}, 0, tmp_path / "o")
    wrong = compute_suggestions(CONTROL, humanoid, {"policy": "wrong"}, 0, tmp_path / "w")
    # three degrees of ankle from the straight stance: the oracle takes the ankle back
    assert oracle[encode(0, 0, 3)] == action_index("ankle", -1)
    # the hip at its +20° end stop: the worst action drives it further (-100)
    assert wrong[encode(20, 0, 0)] == action_index("hip", +1)
    # following the oracle from any posture reaches a goal within 3 x 20 + 3 steps
    nxt, _, _ = transition_table(kernel_of(humanoid))
    goal = (posture_table(kernel_of(humanoid).params) & POSTURE_GOAL) != 0
    rng = np.random.default_rng(0)
    for s in rng.choice(np.flatnonzero(~goal), 50, replace=False):
        for _ in range(63):
            s = nxt[s, oracle[s]]
            if goal[s]:
                break
        assert goal[s]
    record = json.loads((tmp_path / "o" / "diagnostics.json").read_text())
    assert record["oracle_agreement"] == 1.0 and record["role"] == "control"


def test_a_model_control_in_a_domain_without_a_model_is_one_line(tmp_path):
    kilobot = make_env("tlharl/KilobotArena-v0")
    with pytest.raises(
        SpecError,
        match=r"method .model. needs a domain with an exact model.*"
        "use method = 'runs'",
    ) as info:
        compute_suggestions(CONTROL, kilobot, {"policy": "oracle"}, 0, tmp_path)
    assert "\n" not in str(info.value)
    with pytest.raises(SpecError, match="policy must be one of oracle, wrong"):
        compute_suggestions(CONTROL, kilobot, {"policy": "best"}, 0, tmp_path)
    with pytest.raises(SpecError, match="runs must be an integer in"):
        compute_suggestions(
            CONTROL, kilobot, {"policy": "oracle", "method": "runs", "runs": 0}, 0, tmp_path
        )


def test_runs_oracle_learns_the_last_step_to_the_goal(tmp_path):
    lake = make_env("tlharl/FrozenLake-v0", is_slippery=False)
    options = {"method": "runs", "runs": 3, "episodes": 400, "epsilon": 0.3}
    oracle = compute_suggestions(CONTROL, lake, {"policy": "oracle", **options}, 0, tmp_path)
    wrong = compute_suggestions(CONTROL, lake, {"policy": "wrong", **options}, 0, tmp_path)
    assert oracle[14] == 2  # left of the goal: move right
    assert wrong[14] != 2


def test_vote_takes_the_majority_then_the_score():
    choice = np.array([[0, 1, 0], [0, 2, 1], [1, 2, 0]])
    valid = np.array([[True, True, True], [True, True, True], [True, True, False]])
    score = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    # state 2: runs 0 and 1 vote 0 and 1 (run 2 is not valid); the tie goes to the score
    np.testing.assert_array_equal(controls._vote(choice, valid, score, 3), [0, 2, 1])
    none = np.zeros_like(valid)
    np.testing.assert_array_equal(controls._vote(choice, none, score, 3), [-1, -1, -1])


def test_diagnostics_by_hand():
    kilobot = make_kernel("tlharl/KilobotArena-v0")
    table = np.full(kilobot.n_states, -1)
    table[:8] = [0, 0, 1, 2, 3, 3, 3, 0]  # stay x3, forward, right, left x3
    oracle = np.full(kilobot.n_states, 1)
    oracle[0] = -1
    d = table_diagnostics(kilobot, table, oracle=oracle, role="transfer")
    assert d["coverage"] == 8 / 64 and d["suggested_states"] == 8
    assert d["no_action_share"] == 3 / 8
    assert d["action_distribution"] == {
        "stay": 3 / 8,
        "forward": 1 / 8,
        "turn_right": 1 / 8,
        "turn_left": 3 / 8,
    }
    assert d["oracle_agreement"] == 1 / 7  # state 2 among the 7 both cover
    assert d["oracle_coverage_agreement"] == 1 / 63


def test_presets_carry_their_controls_with_the_paper_learner():
    for name, paper in (("soccer-kilobot", "TLHAQL"), ("acrobot-humanoid", "TLHAQ(λ) Hip")):
        spec = get_preset(name)
        roles = {a.name: a.role for a in spec.algorithms}
        controls_ = [a for a in spec.algorithms if a.control and a.provider]
        # one oracle (the reference of every agreement) and one wrong heuristic, by role
        assert sorted(a.role for a in controls_) == ["control", "oracle"]
        assert [a.provider_options["policy"] for a in controls_ if a.oracle] == ["oracle"]
        for a in controls_:
            assert a.algo == spec.algorithm(paper).algo
            assert a.params == spec.algorithm(paper).params  # the same H values
        assert roles[paper] == "main"


# --------------------------------------------------------------------------- spec keys

SPEC = """
name = "lake-sources"
sessions = 5
episodes = 3
seed = 3
metric = "steps"

[env]
id = "tlharl/GridWorld-v0"
options = {{ width = 4, height = 4, slip = 0.1 }}

[[algorithms]]
name = "Q"
algo = "q"

[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
provider_options = {{ episodes = 5 }}
{extra}
"""


def test_role_and_sources_are_validated_and_role_is_not_in_the_run_identity():
    plain = loads_spec(SPEC.format(extra=""))
    assert plain.algorithm("HAQL").role == "main" and plain.algorithm("HAQL").sources == 1
    with_role = loads_spec(SPEC.format(extra='role = "control"\nsources = 1'))
    assert with_role.algorithm("HAQL").role == "control"
    assert with_role.run_identity() == plain.run_identity()
    oracle = loads_spec(SPEC.format(extra='role = "oracle"')).algorithm("HAQL")
    assert oracle.control and oracle.oracle and not with_role.algorithm("HAQL").oracle
    assert loads_spec(SPEC.format(extra="sources = 2")).digest() != plain.digest()
    for extra, message in (
        ('role = "paper"', "role: must be one of main, control, oracle, variant"),
        ("sources = 0", "sources: must be an integer >= 1"),
        (f"sources = {MAX_SOURCES + 1}", f"must be an integer <= {MAX_SOURCES}"),
        ("sources = 1.5", "sources: must be an integer"),
    ):
        with pytest.raises(SpecError, match=message):
            loads_spec(SPEC.format(extra=extra))
    q_sources = SPEC.format(extra="").replace('algo = "q"', 'algo = "q"\nsources = 2')
    with pytest.raises(SpecError, match="uses no heuristic"):
        loads_spec(q_sources)


def test_sources_give_one_table_per_case_base_and_a_source_column(tmp_path):
    spec = loads_spec(SPEC.format(extra="sources = 3"))
    run_experiment(spec, tmp_path / "a", backend="serial", progress=False)
    frame = read_results(tmp_path / "a")
    by_session = frame.groupby(["algorithm", "session"])["source"].unique()
    assert [int(by_session["HAQL", s][0]) for s in range(5)] == [0, 1, 2, 0, 1]
    assert set(frame.loc[frame.algorithm == "Q", "source"]) == {-1}
    index = json.loads((tmp_path / "a" / "heuristics" / "sources.json").read_text())
    records = index["algorithms"]["HAQL"]
    assert [r["source"] for r in records] == [0, 1, 2]
    assert [r["sessions"] for r in records] == [[0, 3], [1, 4], [2]]
    assert records[0]["seed"] == provider_seed(spec)  # source 0 is the shared case base's
    assert len({r["seed"] for r in records}) == 3
    tables = [np.load(tmp_path / "a" / "heuristics" / r["table"]) for r in records]
    assert any(not np.array_equal(tables[0], t) for t in tables[1:])
    # a single-source run shares source 0's table
    single = loads_spec(SPEC.format(extra=""))
    run_experiment(single, tmp_path / "b", backend="serial", progress=False)
    one = json.loads((tmp_path / "b" / "heuristics" / "sources.json").read_text())
    np.testing.assert_array_equal(
        np.load(tmp_path / "b" / "heuristics" / one["algorithms"]["HAQL"][0]["table"]), tables[0]
    )
    # the processes backend gives the same results, and a rerun resumes everything
    run_experiment(spec, tmp_path / "c", backend="processes", workers=2, progress=False)
    pd.testing.assert_frame_equal(read_results(tmp_path / "c"), frame)
    again = run_experiment(spec, tmp_path / "a", backend="serial", progress=False)
    assert again.units_computed == 0 and again.units_resumed == 10


# --------------------------------------------------------------------------- experiment 1


def test_projected_q_is_the_visit_weighted_mean_by_hand():
    q = np.array([[1.0, 0.0], [3.0, 6.0], [5.0, 2.0]])
    visits = np.array([[1, 0], [3, 2], [1, 1]])
    problems = np.array([[0.5, 1.0], [0.5, 1.0], [0.9, 1.0]])
    distinct, q_agg, n_agg = projected_q(q, visits, problems)
    np.testing.assert_array_equal(distinct, [[0.5, 1.0], [0.9, 1.0]])
    np.testing.assert_allclose(q_agg, [[(1 + 9) / 4, 6.0], [5.0, 2.0]])
    np.testing.assert_array_equal(n_agg, [[4, 2], [1, 1]])


def test_projection_disagreement_by_hand():
    from tlharl.paper.soccer_kilobot import projection_disagreement

    q = np.array([[1.0, 0.0], [3.0, 6.0], [5.0, 2.0], [0.0, 9.0]])
    visits = np.array([[1, 0], [3, 2], [1, 1], [0, 0]])
    problems = np.array([[0.5, 1.0], [0.5, 1.0], [0.9, 1.0], [0.9, 1.0]])
    # problem (0.5, 1): mean Q (2.5, 6) -> action 1; state 0 (tried only action 0) greedy 0:
    # disagrees; state 1 greedy 1: agrees; problem (0.9, 1): action 0, state 2 greedy 0:
    # agrees; state 3 was never visited and is not counted
    assert projection_disagreement(q, visits, problems) == {
        "source_states": 4,
        "source_states_visited": 3,
        "distinct_problems": 2,
        "distinct_problems_visited": 2,
        "projection_disagrees": 1,
    }


def test_runs_seed_provider_draws_one_vote_per_provider_seed():
    assert (
        controls._options({"policy": "oracle", "runs_seed": "provider"})["runs_seed"] == "provider"
    )
    with pytest.raises(ConfigError, match="runs_seed"):
        controls._options({"policy": "oracle", "runs_seed": "seven"})
    spec = get_preset("soccer-kilobot-oracle")
    five = [a for a in spec.algorithms if a.sources == 5]
    assert len(five) == 3 and all(a.provider_options["runs_seed"] == "provider" for a in five)
    assert {a.params["xi"] for a in spec.algorithms if "policy" in a.name} == {1e6}
    random = spec.algorithm("Uniform random (ε = 1, control)")
    assert random.params["epsilon"] == 1.0 and random.provider is None


def test_every_paper_experiment_has_a_uniform_random_control():
    from tlharl.report.experiment import control_algorithms

    for name in ("soccer-kilobot", "soccer-kilobot-rewards", "acrobot-humanoid", "lambda-sweep"):
        spec = get_preset(name)
        random = spec.algorithm("Uniform random (ε = 1, control)")
        assert random.algo == "q" and random.params["epsilon"] == 1.0
        assert random.name in control_algorithms(spec.algorithms)[0]


def test_source_sweep_preset_spans_the_lengths_with_five_seeds():
    spec = get_preset("acrobot-source-sweep")
    ha = [a for a in spec.algorithms if a.provider]
    caps = sorted(
        {(a.provider_options["source_episodes_cap"], a.provider_options["stop_rule"]) for a in ha}
    )
    assert caps == [
        (3000, "cap"),
        (9000, "cap"),
        (20000, "cap"),
        (40000, "cap"),
        (100000, "plateau"),
    ]
    assert all(a.sources == 5 for a in ha) and len(ha) == 10
    assert {a.provider for a in ha} == {"casebase-acrobot-hip", "casebase-acrobot-ankle"}


def test_the_mappings_preset_is_the_generated_one_with_all_64_mappings():
    assert preset_text(sensitivity.PRESET) == sensitivity.preset_toml()
    spec = get_preset(sensitivity.PRESET)
    maps = [
        tuple(sorted(a.provider_options["action_map"].items()))
        for a in spec.algorithms
        if a.provider is not None
    ]
    assert len(maps) == len(set(maps)) == 64
    main = [a for a in spec.algorithms if a.role == "main" and a.provider is not None]
    assert [a.provider_options["action_map"] for a in main] == [ACTIONS]
    assert {a.provider for a in spec.algorithms if a.provider} == {"casebase-soccer"}


def test_precedence_none_and_reward_variants_are_in_the_presets():
    spec = get_preset("soccer-kilobot")
    assert spec.algorithm("HAQL (precedence none)").provider_options == {"precedence": "none"}
    rewards = get_preset("soccer-kilobot-rewards")
    assert rewards.env.options == {"goal_reward": 1000.0, "step_reward": -1.0}
    assert rewards.algorithm_names == spec.algorithm_names
    for name in ("soccer-kilobot-robustness", "acrobot-humanoid-robustness"):
        assert max(a.sources for a in get_preset(name).algorithms) >= 10


# --------------------------------------------------------------------------- experiment 2


def test_plateau_rule_by_hand():
    from tlharl.paper.acrobot_humanoid import Plateau

    rule = Plateau(windows=2)
    # the SE of a window [a, b] is |a - b| / 2 (sample SD |a - b| / sqrt 2, over sqrt 2)
    assert not rule.update(np.array([11.0, 9.0]))  # mean 10: the first window, the best
    assert not rule.update(np.array([6.0, 4.0]))  # 10 - 5 = 5 > SE 1: improves
    assert not rule.update(np.array([5.9, 3.9]))  # 5 - 4.9 = 0.1 <= SE 1: flat 1
    assert not rule.update(np.array([3.2, 2.8]))  # 5 - 3 = 2 > SE 0.2: improves, flat 0
    assert not rule.update(np.array([4.0, 2.0]))  # 3 - 3 = 0 <= SE 1: flat 1
    assert rule.update(np.array([3.5, 2.5]))  # 0 <= SE 0.5: flat 2, fires
    assert rule.fired_at == 12
    assert rule.curve[1] == [4, 5.0, pytest.approx(1.0)]
    assert rule.update(np.array([0.0, 0.0]))  # once fired, it stays fired
    assert rule.fired_at == 12


def test_acrobot_plateau_rule_stops_the_source_and_the_cap_rule_does_not():
    from tlharl.envs.acrobot.build import make_kernel as acrobot
    from tlharl.learn import LearnerConfig
    from tlharl.paper import acrobot_humanoid as ah

    source = acrobot(task="balance", max_steps=50)
    config = LearnerConfig(algo="qlambda", alpha=0.1, gamma=0.9, epsilon=0.15, lam=0.3)
    # every episode hits the 50-step cap early on: window means equal, SE 0, flat at once
    common = {
        "greedy_window": 2,
        "plateau_window": 4,
        "plateau_windows": 2,
        "source_episodes_cap": 40,
        "stability_window": 3,
    }
    plateau = ah._options({**common, "stop_rule": "plateau"})
    run, record = ah.learn_acrobot(source, config, plateau, seed=1)
    assert record["stopped_by"] == "plateau"
    assert record["stopped_at_episode"] == record["plateau_at_episode"] == run.episodes
    assert run.episodes < 40 and run.episodes % 4 == 0
    assert [e for e, _, _ in record["plateau_curve"]] == list(range(4, run.episodes + 1, 4))
    cap = ah._options({**common, "stop_rule": "cap"})
    run2, record2 = ah.learn_acrobot(source, config, cap, seed=1)
    assert record2["stopped_by"] == "cap" and run2.episodes == 40
    assert record2["plateau_at_episode"] == record["plateau_at_episode"]  # recorded, not acted on
    assert [e for e, _ in record2["greedy_change"]] == list(range(2, 41, 2))
    assert all(0.0 <= share <= 1.0 for _, share in record2["greedy_change"])
    # chunks continue one session: the plateau run is the cap run's prefix
    np.testing.assert_array_equal(
        run.result.metrics["steps"], run2.result.metrics["steps"][: run.episodes]
    )
    with pytest.raises(ConfigError, match="stop_rule must be one of cap, plateau"):
        ah._options({"stop_rule": "forever"})
    with pytest.raises(ConfigError, match="unknown option"):
        ah._options({"greedy_change_tol": 0.05})


def test_angles_only_variant_is_in_the_preset():
    spec = get_preset("acrobot-humanoid")
    for joint in ("Hip", "Ankle"):
        variant = spec.algorithm(f"TLHAQ(λ) {joint} (angles only)")
        assert variant.provider_options == {"velocity_weight": 0.0}
        assert variant.role == "variant"
        assert variant.provider == spec.algorithm(f"TLHAQ(λ) {joint}").provider


def test_the_standard_trace_variants_stand_beside_the_unstable_learner():
    """lambda-sweep's TLHAQ(λ=0.9) (Eq. 3 read literally) grows without bound at an end
    stop; beside it, labelled sensitivity rows change one trace rule each, then all three
    (Watkins' Q(λ)), everything else equal, and each is compared with TLHAQL."""
    spec = get_preset("lambda-sweep")
    literal = spec.algorithm("TLHAQ(λ=0.9)")
    rules = ("trace_decay", "traces", "cut")
    assert [literal.params[k] for k in rules] == ["lambda", "accumulating", "naive"]
    changed = {
        "TLHAQ(λ=0.9) γλ decay (ours)": {"trace_decay": "gamma_lambda"},
        "TLHAQ(λ=0.9) replacing traces (ours)": {"traces": "replacing"},
        "TLHAQ(λ=0.9) Watkins cut (ours)": {"cut": "watkins"},
        "TLHAQ(λ=0.9) Watkins Q(λ) (ours)": {
            "trace_decay": "gamma_lambda",
            "traces": "replacing",
            "cut": "watkins",
        },
    }
    for name, change in changed.items():
        variant = spec.algorithm(name)
        assert variant.role == "variant" and variant.provider == literal.provider, name
        assert variant.params == {**literal.params, **change}, name
        assert (name, "TLHAQL") in spec.comparisons


def test_sources_computed_in_worker_processes_equal_those_computed_here(tmp_path, monkeypatch):
    """With workers, the providers of sources >= 1 run in a pool (a provider another process
    can find: here a module:function); tables and results equal the serial run's."""
    from tlharl.experiments import backends
    from tlharl.experiments.units import run_provider_job

    text = SPEC.format(extra="sources = 3").replace(
        'provider = "model-value-iteration"',
        'provider = "tlharl.experiments.builtin_providers:model_value_iteration"',
    )
    spec = loads_spec(text)
    run_experiment(spec, tmp_path / "serial", backend="serial", progress=False)
    jobs = []
    real = backends.PoolMap

    def spy(fn, items, workers):
        if fn is run_provider_job:  # the units' pool is a PoolMap too
            jobs.extend(items)
        return real(fn, items, workers)

    monkeypatch.setattr(backends, "PoolMap", spy)
    run_experiment(spec, tmp_path / "pool", backend="processes", workers=2, progress=False)
    assert [len(job.calls) for job in jobs] == [1, 1]  # sources 1 and 2, one provider each
    pd.testing.assert_frame_equal(
        read_results(tmp_path / "pool"), read_results(tmp_path / "serial")
    )
    for name in sorted(p.name for p in (tmp_path / "serial" / "heuristics").glob("*.npy")):
        np.testing.assert_array_equal(
            np.load(tmp_path / "pool" / "heuristics" / name),
            np.load(tmp_path / "serial" / "heuristics" / name),
        )


def test_the_runs_oracle_keeps_every_tied_vote_in_its_optimal_set():
    choice = np.array([[0, 1, 0], [1, 2, 1], [1, 2, 0]])
    valid = np.array([[True, True, True], [True, True, True], [False, True, False]])
    top = controls._top_votes(choice, valid, 3)
    # state 0: one vote each for 0 and 1 (run 2 invalid): both optimal; state 1: 2 beats 1;
    # state 2: 0 and 1 tie again
    np.testing.assert_array_equal(
        top, [[True, True, False], [False, False, True], [True, True, False]]
    )
    assert not controls._top_votes(choice, np.zeros_like(valid), 3).any()
