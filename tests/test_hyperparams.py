"""Hyperparameter files: Table 1 values present and exact; every value sourced; the schema the
reproduction pipeline reads (run.episodes.value, run.max_episode_steps.value)."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from client.hparams import DEFAULT_DIR, HyperparamError, load, load_file, valid_source
from client.tasks import FAMILIES

FILES = [(family.name, a) for family in FAMILIES.values()
         for a in family.algorithms + family.extensions]

TABLE_1 = {   # Table 1 of the paper, as printed
    "ddpg": {"lr_actor": 1e-3, "lr_critic": 1e-3, "gamma": 0.9, "tau": 0.01, "batch_size": 8,
             "buffer_size": 5000, "actor_hidden": 400, "critic_hidden": 200},
    "mbmpc": {"lr": 1e-2, "batch_size": 16, "buffer_size": 10000, "n_candidates": 200,
              "horizon": 20, "hidden": [800, 400]},
}
TABLE_1_EPISODES = {"ddpg": 80, "mbmpc": 100}


@pytest.mark.parametrize("family,algo", FILES)
def test_file_loads_and_every_value_is_sourced(family, algo):
    hp = load(family, algo)
    raw = yaml.safe_load((DEFAULT_DIR / family / f"{algo}.yaml").read_text())
    for sec in ("params", "run"):
        for name, entry in raw[sec].items():
            assert set(entry) == {"value", "source"}, (sec, name)
            assert valid_source(entry["source"]), (sec, name, entry["source"])
            assert hp.sources[f"{sec}.{name}"] == entry["source"].strip()
    assert isinstance(raw["run"]["episodes"]["value"], int) and raw["run"]["episodes"]["value"] > 0
    assert isinstance(raw["run"]["max_episode_steps"]["value"], int)
    # YAML 1.1 reads "1e-3" as a string: every learning rate must be a number
    for name, v in hp.params.items():
        if name.startswith("lr") or name in ("gamma", "tau"):
            assert isinstance(v, float), (name, v)


@pytest.mark.parametrize("algo", ["ddpg", "mbmpc"])
def test_table_1_values_exact(algo):
    hp = load("biped", algo)
    for name, value in TABLE_1[algo].items():
        assert hp.params[name] == value, name
        assert hp.sources[f"params.{name}"].startswith("Table 1"), name
    assert hp.run["episodes"] == TABLE_1_EPISODES[algo]
    assert hp.sources["run.episodes"].startswith("Table 1")
    assert hp.run["max_episode_steps"] == 300          # Section 4.2: 3 s at 0.01 s


def test_cart_table_values_are_assumptions_or_paper():
    for algo in FAMILIES["cart_table"].algorithms:
        hp = load("cart_table", algo)
        for key, src in hp.sources.items():
            # Table 1 is the biped's: cart-table files may reuse it only as a stated assumption
            assert not src.startswith("Table 1"), (algo, key, src)


def test_unsourced_value_is_rejected(tmp_path: Path):
    bad = tmp_path / "x.yaml"
    bad.write_text("algorithm: ddpg\ntask_family: cart_table\nparams:\n  gamma: {value: 0.9}\n"
                   "run:\n  episodes: {value: 1, source: 'assumption: t'}\n"
                   "  max_episode_steps: {value: 1, source: 'assumption: t'}\n")
    with pytest.raises(HyperparamError):
        load_file(bad)
    bad.write_text(bad.read_text().replace("{value: 0.9}", "{value: 0.9, source: 'assumption:'}"))
    with pytest.raises(HyperparamError):
        load_file(bad)
    assert not valid_source("my guess") and valid_source("Section 4.2: 3 s")


def test_only_extensions_cite_other_references():
    """`reference:` sources (another paper or library) are for the extensions (SAC); the paper's
    six say Table 1 / Section / Eq. or state an assumption."""
    for family in FAMILIES.values():
        for algo in family.algorithms + family.extensions:
            hp = load(family.name, algo)
            cites = [k for k, src in hp.sources.items() if src.startswith("reference:")]
            assert bool(cites) == (algo in family.extensions), (family.name, algo, cites)
