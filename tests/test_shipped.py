"""The shipped model and the README's results: present, loadable, and produced by the commands."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from falter_gym.agents.config import CompareConfig, load_run_config
from falter_gym.agents.policies import ENSEMBLE_PREFIX, SB3Policy, ensemble_paths

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*/model.zip"))


def test_a_model_is_shipped_with_its_command() -> None:
    assert MODELS, "models/<name>/model.zip is missing"
    readme = (ROOT / "models" / "README.md").read_text()
    for model in MODELS:
        assert (model.parent / "config.yaml").is_file() and (model.parent / "train_summary.json").is_file()
        assert model.stat().st_size < 5 * 2**20  # small enough to commit
        assert f"`{model.parent.name}`" in readme and "falter " in readme


@pytest.mark.parametrize("model", MODELS, ids=lambda p: p.parent.name)
def test_shipped_model_loads_and_acts_in_the_default_env(model: Path) -> None:
    env = gym.make("falter_gym/Rooms-v0")
    policy = SB3Policy.load(model, env)
    assert policy.normalizer is not None
    obs, _ = env.reset(seed=1_000_000)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == (4,) and np.all(np.abs(action) <= 1.0)
    env.close()


@pytest.mark.parametrize("name", ["quick", "session11"])
def test_compare_config_points_at_shipped_files(name: str) -> None:
    """The compare configs that run from a clean clone name only committed models and training logs."""
    cfg = load_run_config(CompareConfig, name, "compare")
    for entry in cfg.policies:
        for spec in (entry.policy, *entry.other_seeds):
            for path in ensemble_paths(spec) if spec.startswith(ENSEMBLE_PREFIX) else [spec]:
                if path.endswith(".zip"):
                    assert (ROOT / path).is_file(), path
    for run in cfg.training_runs:
        assert (ROOT / run / "imitation_log.json").is_file(), run


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "compare").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_compare_config_loads_and_names_policy_specs(path: Path) -> None:
    """Every shipped compare config (also those naming unshipped runs/) still validates against
    CompareConfig, names its policies once each and gives each a policy spec that load_policy takes."""
    cfg = load_run_config(CompareConfig, str(path), "compare")
    names = [entry.name for entry in cfg.policies]
    assert names and len(set(names)) == len(names)
    for entry in cfg.policies:
        for spec in (entry.policy, *entry.other_seeds):
            paths = ensemble_paths(spec) if spec.startswith(ENSEMBLE_PREFIX) else [spec]
            assert spec in ("expert", "random") or spec.startswith("expert:") or all(q.endswith(".zip") for q in paths)


@pytest.mark.parametrize(
    ("marker", "report"),
    [
        ("results", "agents"),
        ("results-agents1000", "agents_1000"),
        ("results-session42", "session42"),
        ("results-session43", "session43"),
        ("results-full", "full"),
        ("results-session11", "session11"),
        ("results-session15", "session15"),
        ("results-session16", "session16"),
        ("results-session17", "session17"),
        ("results-session19", "session19"),
        ("results-session20", "session20"),
        ("results-session21", "session21"),
        ("results-session22", "session22"),
        ("results-session23", "session23"),
        ("results-session24", "session24"),
        ("results-session25", "session25"),
        ("results-session26", "session26"),
        ("results-session27", "session27"),
        ("results-session28", "session28"),
        ("results-session29", "session29"),
        ("results-session30", "session30"),
        ("results-session32", "session32"),
    ],
)
def test_readme_results_table_is_the_committed_compare_output(marker: str, report: str) -> None:
    """Each generated block of the README is ``falter compare REPORT``'s ``results.md``, verbatim."""
    readme = (ROOT / "README.md").read_text()
    block = re.search(rf"<!-- {marker}:start -->\n(.*?)<!-- {marker}:end -->", readme, flags=re.S)
    assert block, f"README lacks the generated block {marker}"
    generated = (ROOT / "docs" / "results" / report / "results.md").read_text()
    assert block.group(1).strip() == generated.strip()
