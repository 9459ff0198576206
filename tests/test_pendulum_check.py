"""The Pendulum check (reproduction/studies/pendulum_check.py, docs/crosscheck.md): its hyperparameter
files, the planner's Pendulum reward against the env's, the smoke path end to end, and one
cheap, could-fail sign of learning (our DDPG against random torques)."""
from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

from client.hparams import DEFAULT_DIR, load, valid_source
from client.envs import pendulum
from client.tasks import FAMILIES
from reproduction.studies import pendulum_check as pc
from reproduction.studies.publish import main as publish_main

# rl-baselines3-zoo's Pendulum-v1 entries (hyperparams/<algo>.yml at pc.ZOO_COMMIT) as our names
ZOO_VALUES = {
    "ddpg": {"gamma": 0.98, "lr_actor": 1e-3, "lr_critic": 1e-3, "buffer_size": 200000,
             "learn_start": 10000, "noise_sigma": 0.1},
    "sac": {"lr_actor": 1e-3, "lr_critic": 1e-3, "lr_alpha": 1e-3},
    "ppo": {"gamma": 0.9, "lr_actor": 1e-3, "clip_eps": 0.2, "batch_steps": 4 * 1024},
}
ZOO_STEPS = {"ddpg": 20000, "sac": 20000, "ppo": 100000}


@pytest.mark.parametrize("algo", pc.ALGOS)
def test_file_loads_and_every_value_is_sourced(algo):
    hp = load(pc.FAMILY, algo)
    raw = yaml.safe_load((DEFAULT_DIR / pc.FAMILY / f"{algo}.yaml").read_text())
    for sec in ("params", "run"):
        for name, entry in raw[sec].items():
            assert set(entry) == {"value", "source"} and valid_source(entry["source"]), (sec, name)
    assert hp.run["max_episode_steps"] == pendulum.MAX_EPISODE_STEPS
    for name, v in hp.params.items():            # YAML 1.1 reads "1e-3" as a string
        if name.startswith("lr") or name in ("gamma", "tau"):
            assert isinstance(v, float), (name, v)


@pytest.mark.parametrize("algo", sorted(ZOO_VALUES))
def test_zoo_values_and_budget(algo):
    hp = load(pc.FAMILY, algo)
    for name, value in ZOO_VALUES[algo].items():
        assert hp.params[name] == value, name
        assert "rl-baselines3-zoo" in hp.sources[f"params.{name}"], name
    assert hp.run["episodes"] * hp.run["max_episode_steps"] == ZOO_STEPS[algo]
    assert "rl-baselines3-zoo" in hp.sources["run.episodes"]


def test_planner_penalty_is_the_env_cost():
    """At zero torque Pendulum-v1 pays exactly −(θ² + 0.1 θ̇²) of the state before the step: the
    planner's penalty of that observation."""
    from client.algorithms.common import tf, tf1

    family = FAMILIES["pendulum"]
    assert family.predicted_penalty is pendulum.predicted_penalty and family.bonus == 0.0
    env = gym.make(pendulum.ENV_ID)
    obs, _ = env.reset(seed=3)
    observations, rewards = [], []
    for _ in range(60):
        observations.append(obs)
        obs, reward, *_ = env.step(np.zeros(1, np.float32))
        rewards.append(reward)
    env.close()
    batch = np.asarray(observations, np.float32)
    penalty, alive = family.predicted_penalty(batch.astype(np.float64))
    assert alive is None                                   # Pendulum only truncates
    np.testing.assert_allclose(-penalty, rewards, rtol=1e-5, atol=1e-6)
    with tf.Graph().as_default():                          # the planner's in-graph reading
        in_graph, _ = family.predicted_penalty(tf.constant(batch), tf.atan2)
        with tf1.Session() as sess:
            np.testing.assert_allclose(-sess.run(in_graph), rewards, rtol=1e-4, atol=1e-5)


def test_smoke_end_to_end_and_reuse(tmp_path, capsys):
    assert pc.main(["--scale", "smoke", "--out", str(tmp_path)]) == 0
    base = tmp_path / "smoke"
    md = (base / "pendulum-check.md").read_text()
    rows = [line for line in md.splitlines() if line.startswith("| ") and "---" not in line]
    header, body = rows[0], rows[1:]
    for column in ("ours: eval return", "published (zoo)", "floor (−2 std)", "verdict"):
        assert column in header
    assert len(body) == len(pc.ALGOS) + 1 and body[-1].startswith("| random torques")
    with open(base / "pendulum-check.csv") as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == pc.COLUMNS and [r["algorithm"] for r in table] == list(pc.ALGOS)
    for r in table:
        assert r["verdict"] in ("within the published spread", "below")
        assert float(r["published_mean"]) == pc.BENCHMARK[pc.ANALOGUE[r["algorithm"]][0]].mean
        assert int(r["budget_steps"]) == pc.SMOKE_EPISODES * pc.SMOKE_MAX_STEPS
    assert (base / "pendulum-check.png").stat().st_size > 0
    for algo in pc.ALGOS:
        assert (base / "pendulum-check" / "runs" / algo / "seed1.json").exists()
    capsys.readouterr()
    assert pc.main(["--scale", "smoke", "--out", str(tmp_path)]) == 0   # all reused
    assert f"{len(pc.ALGOS)} runs reused, 0 to train" in capsys.readouterr().out
    _published_and_reported_from_the_ledger(tmp_path, capsys)


def _published_and_reported_from_the_ledger(results, capsys) -> None:
    """The smoke check's records into a scratch ledger (``make publish``), checked and never
    overwritten; then the report and the docs table from the ledger alone."""
    ledger = results.with_name(results.name + "-ledger")      # outside the results root

    def publish() -> tuple[int, str, str]:
        code = publish_main(["--scale", "smoke", "--out", str(results), "--ledger", str(ledger),
                             "--uncommitted-ok"])
        said = capsys.readouterr()
        return code, said.out, said.err

    code, out, _ = publish()
    assert code == 0 and out.count("publish: added smoke/pendulum-check/runs/") == len(pc.ALGOS)
    record_path = results / "smoke" / "pendulum-check" / "runs" / "ddpg" / "seed1.json"
    record = json.loads(record_path.read_text())
    record["train_wall_s"] += 1.0                 # the same run, timed again: not a new entry
    record_path.write_text(json.dumps(record))
    code, out, _ = publish()
    assert code == 0 and "publish: beside" not in out and "0 added" in out, out
    record["eval_returns"][0] -= 1.0             # another run's returns: beside, never over
    record_path.write_text(json.dumps(record))
    code, out, _ = publish()
    assert code == 0 and "beside smoke/pendulum-check/runs/ddpg/also/1/seed1.json" in out
    running = results / "smoke" / "pendulum-check" / "runs" / "sac" / "seed1.json"
    unfinished = {**json.loads(running.read_text()), "status": "running"}
    running.write_text(json.dumps(unfinished))
    code, _, err = publish()
    assert code == 1 and "not smoke/pendulum-check/runs/sac/seed1.json: status 'running'" in err

    mirror = results / "from-ledger"
    assert pc.main(["--scale", "smoke", "--from", "ledger", "--ledger", str(ledger),
                    "--out", str(mirror)]) == 0
    assert "Made by" in capsys.readouterr().out
    assert ((mirror / "smoke" / "pendulum-check.csv").read_text()      # the first copies' rows
            == (ledger / "smoke" / "pendulum-check.csv").read_text())
    lines = pc.docs_lines(ledger, "results", scale="smoke")
    assert f"{len(pc.ALGOS)} runs, made on" in lines[0]
    rows = [line for line in lines if line.startswith("| ") and "---" not in line][1:]
    assert [r.split(" | ")[0][2:] for r in rows] == [pc.ALGORITHM_LABELS[a] for a in pc.ALGOS] + [
        "random torques"]
    assert pc.main(["--scale", "smoke", "--from", "ledger", "--ledger", str(ledger), "--out",
                    str(mirror), "--set", "lr=0.1"]) == 2          # --from ledger trains nothing


def test_ddpg_beats_random_torques():
    """Our DDPG with the zoo's values, but learning from step 500 and a batch of 64, after
    3000 steps (15 episodes): its deterministic return on 5 evaluation episodes beats random
    torques on the same episodes by at least 300. Measured on seed 1: −349 against −1297 for
    random torques on the same 5 episodes; a DDPG that learned nothing leaves the pendulum hanging
    and scores like random torques (our PG and AC-MC after 1e5 steps: −1219, −1220)."""
    config = pc.run_config("ddpg", "paper", 1)
    config["params"].update(learn_start=500, batch_size=64)
    config["episodes"], config["eval_seeds"] = 15, config["eval_seeds"][:5]
    record = pc.train_and_evaluate(config)
    random_torques = pc.random_policy_returns(config["eval_seeds"])
    assert np.mean(record["eval_returns"]) > np.mean(random_torques) + 300, (
        record["eval_returns"], random_torques)


def test_variant_changes_values_and_lives_apart(tmp_path):
    """``--set``: a variant replaces values of the file (and the budget), is stored apart from
    the check's own runs, and refuses a value the algorithm does not have."""
    base = pc.run_config("pg", "paper", 1)
    variant = pc.run_config("pg", "paper", 1, {"episodes": 7, "lr": 1e-3})
    assert (variant["episodes"], variant["params"]["lr"]) == (7, 1e-3)
    assert "changes" not in base and base["params"]["lr"] != 1e-3
    assert pc._record_path(tmp_path, "pg", 1, variant["changes"]) != pc._record_path(tmp_path, "pg", 1)
    with pytest.raises(ValueError, match="no value"):
        pc.run_config("pg", "paper", 1, {"learning_rate": 1e-3})
