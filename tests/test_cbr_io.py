"""Case-base files: round trips and rejection of truncated, mistyped and hostile files."""

from __future__ import annotations

import json
import pickle
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tlharl.cbr import SCHEMA_VERSION, CaseBase, load_case_base, save_case_base
from tlharl.errors import FileFormatError


def sample_case_base(n: int = 5, d: int = 2, n_actions: int = 3, seed: int = 0) -> CaseBase:
    rng = np.random.default_rng(seed)
    return CaseBase(
        rng.normal(size=(n, d)),
        rng.integers(0, n_actions, size=n),
        n_actions,
        feature_names=[f"f{i}" for i in range(d)],
        feature_units=["rad"] * d,
        source_states=rng.permutation(100)[:n],
        q_values=rng.normal(size=(n, n_actions)),
        action_names=[f"a{i}" for i in range(n_actions)],
        metadata={"source_env": "x", "seed": 3, "ok": True, "tol": 0.5},
    )


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 20),
    d=st.integers(1, 4),
    n_actions=st.integers(1, 6),
    seed=st.integers(0, 1000),
    suffix=st.sampled_from([".json", ".npz"]),
)
def test_round_trip(tmp_path_factory, n, d, n_actions, seed, suffix):
    cb = sample_case_base(n, d, n_actions, seed)
    path = tmp_path_factory.mktemp("cb") / f"cb{suffix}"
    save_case_base(cb, path)
    back = load_case_base(path)
    assert back == cb
    np.testing.assert_array_equal(back.problems, cb.problems)  # bit-exact floats
    assert back.problems.dtype == np.float64 and back.actions.dtype == np.int64


def test_round_trip_without_optional_columns(tmp_path):
    cb = CaseBase([[0.5]], [0], 2)
    for suffix in (".json", ".npz"):
        save_case_base(cb, tmp_path / f"cb{suffix}")
        back = load_case_base(tmp_path / f"cb{suffix}")
        assert back == cb and back.source_states is None and back.q_values is None


def test_json_layout_has_schema_version(tmp_path):
    save_case_base(sample_case_base(), tmp_path / "cb.json")
    data = json.loads((tmp_path / "cb.json").read_text())
    assert data["schema_version"] == SCHEMA_VERSION
    assert data["format"] == "tlharl.casebase"


def test_save_is_atomic_and_leaves_no_temporaries(tmp_path):
    path = tmp_path / "cb.json"
    path.write_text("old")
    save_case_base(sample_case_base(), path)
    assert [p.name for p in tmp_path.iterdir()] == ["cb.json"]
    with pytest.raises(FileFormatError, match="does not exist"):
        save_case_base(sample_case_base(), tmp_path / "missing" / "cb.json")
    with pytest.raises(FileFormatError, match=r"\.json or \.npz"):
        save_case_base(sample_case_base(), tmp_path / "cb.txt")


def write_json(tmp_path, data, name="cb.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def good_dict():
    return sample_case_base().to_dict()


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.update(schema_version=99), "schema_version 99"),
        (lambda d: d.update(schema_version="1"), "integer"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.pop("actions"), "missing"),
        (lambda d: d.update(extra=1), "unknown"),
        (lambda d: d.update(actions=[0, 1, 2, 3, 1]), r"\[0, 3\)"),
        (lambda d: d.update(actions=[0.0, 1.0, 2.0, 0.0, 1.0]), "integers"),
        (lambda d: d.update(actions=[True, 1, 2, 0, 1]), "numbers"),
        (lambda d: d.update(problems=[[0.0, 1.0]] * 4 + [[0.0]]), "ragged|2-d"),
        (lambda d: d.update(problems=[["a", "b"]] * 5), "numbers"),
        (lambda d: d.update(problems=[[0.0, 1.0]] * 4), "shape"),
        (lambda d: d.update(q_values=[[0.0]] * 5), "q_values"),
        (lambda d: d.update(n_actions=0), "n_actions"),
        (lambda d: d.update(feature_names="f0"), "feature_names"),
        (lambda d: d.update(metadata={"k": [1, 2]}), "metadata"),
        (lambda d: d.update(source_states=[-1, 0, 1, 2, 3]), "source_states"),
        (lambda d: d.update(problems=[], actions=[]), "2-d|at least one"),
    ],
)
def test_json_rejects_mistyped_fields(tmp_path, mutate, match):
    d = good_dict()
    mutate(d)
    with pytest.raises(FileFormatError, match=match):
        load_case_base(write_json(tmp_path, d))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            '{"schema_version": 1, "n_actions": 2, "problems": [[NaN]], "actions": [0]}',
            "non-finite",
        ),
        ('{"schema_version": 1, "n_actions": 2, "problems": [[Infinity]], "actions": [0]}', "non"),
        ('{"schema_version": 1, "n_actions": 2, "problems": [[1e999]], "actions": [0]}', "NaN or"),
        ("[1, 2, 3]", "object"),
        ("[" * 100000 + "]" * 100000, "nested|JSON"),
        (
            '{"schema_version": 1, "n_actions": 2, "problems": [[0.0]], '
            '"actions": [99999999999999999999]}',
            "out-of-range|actions",
        ),
        ("", "invalid or truncated"),
    ],
)
def test_json_rejects_hostile_text(tmp_path, text, match):
    with pytest.raises(FileFormatError, match=match):
        load_case_base(write_json(tmp_path, text))


def test_json_rejects_truncation_at_every_cut(tmp_path):
    save_case_base(sample_case_base(), tmp_path / "cb.json")
    full = (tmp_path / "cb.json").read_text()
    for cut in range(0, len(full) - 2, max(1, len(full) // 40)):
        (tmp_path / "cut.json").write_text(full[:cut])
        with pytest.raises(FileFormatError):
            load_case_base(tmp_path / "cut.json")


def test_json_rejects_non_utf8(tmp_path):
    (tmp_path / "cb.json").write_bytes(b"\xff\xfe{\x00")
    with pytest.raises(FileFormatError, match="UTF-8"):
        load_case_base(tmp_path / "cb.json")


def npz_arrays():
    cb = sample_case_base()
    return {
        "schema_version": np.array(SCHEMA_VERSION),
        "n_actions": np.array(3),
        "problems": cb.problems.copy(),
        "actions": cb.actions.copy(),
        "feature_names": np.array(cb.feature_names),
    }


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda a: a.update(actions=a["actions"].astype(np.float64)), "integers"),
        (lambda a: a.update(problems=a["problems"].astype(np.str_)), "floating|numbers"),
        (lambda a: a.update(problems=a["problems"][:, :, None]), "2-d"),
        (lambda a: a.update(schema_version=np.array(2.0)), "schema_version"),
        (lambda a: a.update(schema_version=np.array([1])), "schema_version"),
        (lambda a: a.update(actions=a["actions"] + 10), "actions must lie"),
        (lambda a: a.update(evil=np.zeros(1)), "unknown"),
        (lambda a: a.pop("problems"), "missing"),
        (lambda a: a.update(problems=np.full((5, 2), np.nan)), "NaN"),
        (lambda a: a.update(feature_names=np.arange(2)), "feature_names"),
        (lambda a: a.update(metadata=np.array("{not json")), "metadata"),
    ],
)
def test_npz_rejects_mistyped_arrays(tmp_path, mutate, match):
    arrays = npz_arrays()
    mutate(arrays)
    np.savez(tmp_path / "cb.npz", **arrays)
    with pytest.raises(FileFormatError, match=match):
        load_case_base(tmp_path / "cb.npz")


class _Boom:
    """Unpickling this would create a marker file: the loader must never unpickle."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_npz_never_unpickles(tmp_path):
    marker = tmp_path / "pwned"
    arrays = npz_arrays()
    arrays["problems"] = np.array([_Boom(marker)] * 5, dtype=object)
    np.savez(tmp_path / "cb.npz", **arrays)  # object array: stored as a pickle
    with pytest.raises(FileFormatError):
        load_case_base(tmp_path / "cb.npz")
    # a bare pickle renamed .npz, and one renamed .json
    (tmp_path / "p.npz").write_bytes(pickle.dumps(_Boom(marker)))
    with pytest.raises(FileFormatError):
        load_case_base(tmp_path / "p.npz")
    (tmp_path / "p.json").write_bytes(pickle.dumps(_Boom(marker)))
    with pytest.raises(FileFormatError):
        load_case_base(tmp_path / "p.json")
    assert not marker.exists()


def test_npz_rejects_truncation_and_garbage(tmp_path):
    save_case_base(sample_case_base(), tmp_path / "cb.npz")
    full = (tmp_path / "cb.npz").read_bytes()
    for cut in (0, 10, len(full) // 3, len(full) // 2, len(full) - 30):
        (tmp_path / "cut.npz").write_bytes(full[:cut])
        with pytest.raises(FileFormatError):
            load_case_base(tmp_path / "cut.npz")
    with zipfile.ZipFile(tmp_path / "z.npz", "w") as z:
        z.writestr("problems.npy", b"not an npy header")
    with pytest.raises(FileFormatError):
        load_case_base(tmp_path / "z.npz")


def test_missing_file_and_wrong_suffix(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        load_case_base(tmp_path / "none.json")
    (tmp_path / "cb.yaml").write_text("x")
    with pytest.raises(FileFormatError, match=r"\.json or \.npz"):
        load_case_base(tmp_path / "cb.yaml")
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(FileFormatError, match="regular file"):
        load_case_base(tmp_path / "dir.json")


def test_expected_action_count(tmp_path):
    save_case_base(sample_case_base(), tmp_path / "cb.json")
    assert load_case_base(tmp_path / "cb.json", n_actions=3).n_actions == 3
    with pytest.raises(FileFormatError, match="expected 4"):
        load_case_base(tmp_path / "cb.json", n_actions=4)
