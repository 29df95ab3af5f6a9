"""Named experiment presets: the paper's experiments and a small demo.

Each preset is a TOML spec (:mod:`.spec`) shipped as package data in
``tlharl/experiments/presets/NAME.toml``:

* ``soccer-kilobot`` — experiment 1, Figs. 3–4 (Sect. 5.1);
* ``acrobot-humanoid`` — experiment 2, Figs. 7–8 (Sect. 5.2);
* ``lambda-sweep`` — TLHAQL against TLHAQ(λ), λ = 0.3, 0.6, 0.9, Figs. 9–10;
* ``frozenlake-demo`` — not from the paper: Q, Q(λ), HAQL on FrozenLake.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from tlharl.errors import SpecError
from tlharl.experiments.spec import ExperimentSpec, load_spec, loads_spec

#: The paper's experiments, in the paper's order: what `tlharl reproduce` runs by default.
PAPER_PRESETS = ("soccer-kilobot", "acrobot-humanoid", "lambda-sweep")


def _folder():
    return resources.files("tlharl.experiments").joinpath("presets")


def preset_names() -> tuple[str, ...]:
    """Every preset name: the paper's first (in order), then the others sorted."""
    found = sorted(p.name[: -len(".toml")] for p in _folder().iterdir() if p.name.endswith(".toml"))
    return tuple(n for n in PAPER_PRESETS if n in found) + tuple(
        n for n in found if n not in PAPER_PRESETS
    )


def preset_text(name: str) -> str:
    """The TOML text of preset ``name``."""
    if name not in preset_names():
        raise SpecError(
            f"unknown experiment {name!r}; accepted: {', '.join(preset_names())} "
            "or the path of a .toml spec"
        )
    return _folder().joinpath(f"{name}.toml").read_text(encoding="utf-8")


def get_preset(name: str) -> ExperimentSpec:
    """The validated spec of preset ``name`` (SpecError listing the presets if unknown)."""
    spec = loads_spec(preset_text(name), source=f"preset {name}")
    if spec.name != name:  # pragma: no cover - a packaging mistake
        raise SpecError(f"preset {name}: its name key says {spec.name!r}")
    return spec


def resolve_experiment(name_or_path: str | Path) -> ExperimentSpec:
    """A preset by name, or a spec file by path (anything ending in ``.toml`` or existing)."""
    text = str(name_or_path)
    if text in preset_names():
        return get_preset(text)
    path = Path(text)
    if text.endswith(".toml") or path.exists():
        return load_spec(path)
    raise SpecError(
        f"unknown experiment {text!r}; accepted: {', '.join(preset_names())} "
        "or the path of a .toml spec"
    )
