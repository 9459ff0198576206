"""MB-MPC: model-based RL with random-shooting MPC, after Nagabandi et al. 2018 (the paper's [25]).

Dynamics model: an MLP f_theta(s, a) predicting the NORMALISED state change. Inputs s and a, and
the targets s_{t+1} - s_t, are normalised to zero mean and unit variance with statistics of the
current dataset D (refit before every training phase). Loss, Eq. (22):
    eps(theta) = 1/|D| sum_{(s_t, a_t, s_t+1) in D} 1/2 || norm(s_{t+1} - s_t) - f_theta(s_t, a_t) ||²
(the paper prints the norm unsquared; Nagabandi et al. and every implementation square it.)

Controller: at every step, sample N candidate sequences of H actions uniformly in the action box,
(`candidate_scale` = 1 is the whole box, as in Nagabandi et al.; smaller samples a centred
sub-box), roll all of them through the model from the current state (ALL N x H predictions in ONE
Session.run: the H steps are unrolled in the graph), score each with the task's reward computed
in-graph on the predicted states, and execute the first action of the best sequence.

Data: `random_episodes` episodes of uniform random actions, then MPC episodes aggregated into D
(a FIFO of `buffer_size` transitions); the model is (re)trained with `train_steps` minibatch
steps at the end of every episode from the last random one on.

Task rewards in-graph (`reward` hyperparameter):
    cart_table: theta = atan2(sin, cos); r = 1/(theta² + 1) (Eq. 23), 0 once |theta| > limit (15°)
    biped:      r = -p_x² - p_y² + 10 (Eq. 24), p = `zmp_scale` x the observed ZMP (the env
                observes metres and rewards centimetres: zmp_scale = 100)
"""
from __future__ import annotations

import numpy as np

from .common import ReplayBuffer, TFAgent, mlp, tf, tf1


def _reward_cart_table(s: tf.Tensor, theta_limit: float, zmp_scale: float = 1.0) -> tuple[tf.Tensor, tf.Tensor]:
    theta = tf.atan2(s[:, 1], s[:, 0])
    return 1.0 / (tf.square(theta) + 1.0), tf.cast(tf.abs(theta) <= theta_limit, tf.float32)  # Eq. (23)


def _reward_biped(s: tf.Tensor, theta_limit: float, zmp_scale: float = 1.0) -> tuple[tf.Tensor, tf.Tensor]:
    px, py = zmp_scale * s[:, 0], zmp_scale * s[:, 1]       # observation in m, reward unit (cm)
    r = -tf.square(px) - tf.square(py) + 10.0                                    # Eq. (24)
    return r, tf.ones_like(r)


TASK_REWARDS = {"cart_table": _reward_cart_table, "biped": _reward_biped}


class MBMPC(TFAgent):
    name = "mbmpc"

    # ------------------------------------------------------------------ networks
    def _build(self) -> None:
        hp = self.hp
        od, ad = self.obs_dim, self.act_dim
        hidden, act_fn = hp["hidden"], hp["activation"]

        def stat(name, dim, init):
            return tf1.get_variable(name, [dim], tf.float32, tf1.constant_initializer(init),
                                    trainable=False)
        with tf1.variable_scope("norm"):
            self.stats = {k: stat(k, d, i) for k, d, i in [
                ("s_mean", od, 0.0), ("s_std", od, 1.0), ("a_mean", ad, 0.0), ("a_std", ad, 1.0),
                ("d_mean", od, 0.0), ("d_std", od, 1.0)]}
        st = self.stats
        self.stats_ph = {k: tf1.placeholder(tf.float32, v.shape) for k, v in st.items()}
        self.set_stats = tf.group(*[tf1.assign(v, self.stats_ph[k]) for k, v in st.items()])

        def model(s, a):   # f_theta on raw s, a -> normalised delta
            x = tf.concat([(s - st["s_mean"]) / st["s_std"], (a - st["a_mean"]) / st["a_std"]], 1)
            return mlp(x, hidden, od, "dynamics", act_fn)

        # training, Eq. (22)
        self.s_ph = tf1.placeholder(tf.float32, [None, od], "s")
        self.a_ph = tf1.placeholder(tf.float32, [None, ad], "a")
        self.s2_ph = tf1.placeholder(tf.float32, [None, od], "s2")
        with tf1.variable_scope("model", reuse=tf1.AUTO_REUSE):
            pred = model(self.s_ph, self.a_ph)
            target = ((self.s2_ph - self.s_ph) - st["d_mean"]) / st["d_std"]
            self.loss = tf.reduce_mean(0.5 * tf.reduce_sum(tf.square(target - pred), 1))   # Eq. (22)
            self.train_op = tf1.train.AdamOptimizer(hp["lr"]).minimize(self.loss)

            # planning: N candidates x H steps, unrolled, one run
            n, h = hp["n_candidates"], hp["horizon"]
            self.s0_ph = tf1.placeholder(tf.float32, [od], "s0")
            self.cand_ph = tf1.placeholder(tf.float32, [n, h, ad], "candidates")
            reward_fn = TASK_REWARDS[hp["reward"]]
            limit = np.deg2rad(hp.get("theta_limit_deg", 15.0))
            s = tf.tile(self.s0_ph[None], [n, 1])
            ret, alive = tf.zeros([n]), tf.ones([n])
            for t in range(h):
                s = s + model(s, self.cand_ph[:, t]) * st["d_std"] + st["d_mean"]
                r, ok = reward_fn(s, limit, hp.get("zmp_scale", 1.0))
                alive = alive * ok
                ret = ret + alive * r
            self.returns = ret
            self.best_action = self.cand_ph[tf.argmax(ret, output_type=tf.int32), 0]

    def _after_init(self) -> None:
        if not hasattr(self, "data"):
            self.data = ReplayBuffer(self.obs_dim, self.act_dim, self.hp["buffer_size"])
            self.episodes = 0
        self.last_loss = float("nan")

    # ------------------------------------------------------------------ act
    def plan(self, obs: np.ndarray) -> np.ndarray:
        """Random shooting: the first action of the best of N sampled H-step sequences."""
        hp = self.hp
        scale = hp["candidate_scale"]
        cand = self.rng.uniform(scale * self.act_low, scale * self.act_high,
                                (hp["n_candidates"], hp["horizon"], self.act_dim)).astype(np.float32)
        return self.plan_candidates(obs, cand)[0]

    def plan_candidates(self, obs: np.ndarray, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(first action of the best candidate, predicted returns of all), one Session.run."""
        return self.sess.run([self.best_action, self.returns],
                             {self.s0_ph: np.asarray(obs, np.float32), self.cand_ph: candidates})

    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        if self.episodes < self.hp["random_episodes"]:
            return self.rng.uniform(self.act_low, self.act_high).astype(np.float32)
        return self.plan(obs)

    # ------------------------------------------------------------------ observe / update
    def observe(self, obs, act, reward, next_obs, terminated, truncated) -> None:
        self.data.add(obs, act, reward, next_obs, float(terminated))     # aggregated dataset D

    def end_episode(self) -> None:
        self.episodes += 1
        if self.episodes >= self.hp["random_episodes"]:
            self.fit()

    def fit(self) -> float:
        """Refit the normalisation statistics on D, then `train_steps` steps on Eq. (22)."""
        d = self.data
        s, a, s2 = d.obs[:d.count], d.act[:d.count], d.next_obs[:d.count]
        delta = s2 - s
        vals = {"s_mean": s.mean(0), "s_std": s.std(0) + 1e-6, "a_mean": a.mean(0),
                "a_std": a.std(0) + 1e-6, "d_mean": delta.mean(0), "d_std": delta.std(0) + 1e-6}
        self.sess.run(self.set_stats, {self.stats_ph[k]: v for k, v in vals.items()})
        for _ in range(self.hp["train_steps"]):
            idx = self.rng.integers(0, d.count, self.hp["batch_size"])
            self.last_loss, _ = self.sess.run([self.loss, self.train_op],
                                              {self.s_ph: s[idx], self.a_ph: a[idx], self.s2_ph: s2[idx]})
        return float(self.last_loss)

    # ------------------------------------------------------------------ save / restore
    def _extra_state(self) -> dict:
        return {"data": self.data, "episodes": self.episodes}

    def _load_extra_state(self, state: dict) -> None:
        self.data, self.episodes = state["data"], state["episodes"]
