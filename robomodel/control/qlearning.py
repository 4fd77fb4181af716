"""Q-learning of PD gains in real time: the study's Algorithm 2.

At each decision the agent picks a gain increment a = (a_p, a_d),
a_p in {+5, +3, 0, -3, -5} and a_d in {+1, +0.5, 0, -0.5, -1} (25 actions, the same
increment on every joint, gains clipped to [``min_factor``, ``max_factor``] times the
initial gains), by

    a = argmax_a' Q(s, a'),
    s = (q / pi, dq / v_s, e_p / e_s, e_v / v_e, ||e_p|| / e_s, ||e_v|| / v_e),

epsilon-greedy while learning. Q is the study's network with the state *and the action*
as inputs; the action enters as the gains it leads to, (Kp + a_p) / Kp_0 and
(Kd + a_d) / Kd_0 (mean over joints), with a_p / 5 and a_d / 1, so that what the network
learns about one gain level carries over to every action that reaches it. PD with the
new gains then runs for ``horizon`` agent steps of ``reward_every`` control steps each,
and the target of Q(s, a) is the truncated return over those five steps (the study's
five-term sum, no discount and no bootstrap),

    Q~ = sum_{i=1}^{5} r_i,   r_i = mean over agent step i of r(s_k),
    r(s) = exp(-||e_p / e_s||^2) + exp(-||e_v / v_e||^2) - c ||tau / tau_ref||^2 / n,

(the study's eq. 1 on scaled errors, plus an optional torque cost c). (s, a, Q~) goes
into a replay buffer, and after each decision ``train_steps`` Adam steps on random
minibatches fit the network (squared error). With ``reward_every = 1`` an agent step is
a control step, as in the study's simulation loop; at 1 kHz the effect of a gain change
on five 1 ms errors is below the noise of the fit, so the default agent step is 4 ms
(decisions every 20 ms).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robomodel.control._mlp import TanhNetwork
from robomodel.control.base import Reference, finite_inputs, per_joint, positive
from robomodel.errors import ConfigError

__all__ = ["QLearningGains"]

KP_STEPS = (5.0, 3.0, 0.0, -3.0, -5.0)
KD_STEPS = (1.0, 0.5, 0.0, -0.5, -1.0)


def _adam(net: TanhNetwork, state: list, grad: np.ndarray, rate: float) -> None:
    m, v, t = state
    t += 1
    m[:] = 0.9 * m + 0.1 * grad
    v[:] = 0.999 * v + 0.001 * grad**2
    net.params -= rate * (m / (1 - 0.9**t)) / (np.sqrt(v / (1 - 0.999**t)) + 1e-8)
    state[2] = t


class QLearningGains:
    """PD whose gains a Q-network moves at every decision (Algorithm 2).

    Parameters
    ----------
    kp, kd : the initial gains (per joint); every episode starts from them.
    n_joints : n.
    horizon : agent steps per decision, the terms of the truncated return (5: the study).
    reward_every : control steps per agent step (the reward of an agent step is the mean
        of r over its control steps); a decision lasts ``horizon * reward_every`` steps.
    hidden : hidden layer sizes of the Q network.
    epsilon, epsilon_decay, min_epsilon : exploration, decayed once per episode.
    learning_rate : Adam step size; ``train_steps`` minibatches per decision.
    batch_size, buffer_size : replay minibatch and capacity.
    error_scale : (e_s, v_e, v_s) in rad, rad/s, rad/s: the errors are divided by
        them in the reward and the state (the study's reward on raw radians is flat).
    torque_cost : c, the weight of the normalised squared torque in the reward (0: the study).
    torque_scale : tau_ref per joint (N m) of the torque cost.
    min_factor, max_factor : the gains stay within these multiples of the initial ones.
    seed : seeds the network, exploration and minibatches.

    Attributes
    ----------
    kp, kd : the current gains; ``schedule`` the (t, Kp, Kd) of the last episode's decisions.
    """

    def __init__(
        self,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        n_joints: int,
        *,
        horizon: int = 5,
        reward_every: int = 4,
        hidden: Sequence[int] = (32, 32),
        epsilon: float = 0.3,
        epsilon_decay: float = 0.9,
        min_epsilon: float = 0.02,
        learning_rate: float = 1e-3,
        train_steps: int = 2,
        batch_size: int = 64,
        buffer_size: int = 50000,
        error_scale: Sequence[float] = (0.1, 0.15, 2.0),
        torque_cost: float = 0.0,
        torque_scale: float | Sequence[float] = 1.0,
        min_factor: float = 0.5,
        max_factor: float = 5.0,
        seed: int | None = 0,
    ) -> None:
        n = int(n_joints)
        self.kp0 = per_joint(kp, "kp", n, allow_zero=False)  # the initial gains
        self.kd0 = per_joint(kd, "kd", n, allow_zero=False)
        if int(horizon) < 1 or int(reward_every) < 1:
            raise ConfigError("need horizon >= 1 and reward_every >= 1")
        if int(batch_size) < 1 or int(buffer_size) < int(batch_size) or int(train_steps) < 1:
            raise ConfigError("need buffer_size >= batch_size >= 1 and train_steps >= 1")
        if not (0 <= min_epsilon <= epsilon <= 1 and 0 < epsilon_decay <= 1):
            raise ConfigError("need 0 <= min_epsilon <= epsilon <= 1 and 0 < epsilon_decay <= 1")
        if len(error_scale) != 3 or any(not (np.isfinite(s) and s > 0) for s in error_scale):
            raise ConfigError(f"error_scale must be three positive scales, got {error_scale}")
        if not torque_cost >= 0 or not 0 < min_factor <= 1 <= max_factor < np.inf:
            raise ConfigError("need torque_cost >= 0 and 0 < min_factor <= 1 <= max_factor")
        self.n_joints = n
        self.horizon, self.reward_every = int(horizon), int(reward_every)
        self.decision_steps = self.horizon * self.reward_every
        self.epsilon, self.epsilon_decay, self.min_epsilon = epsilon, epsilon_decay, min_epsilon
        self.learning_rate = positive("learning_rate", learning_rate)
        self.train_steps = int(train_steps)
        self.batch_size, self.buffer_size = int(batch_size), int(buffer_size)
        self.e_s, self.v_e, self.v_s = (float(s) for s in error_scale)
        self.torque_cost = float(torque_cost)
        self.torque_scale = per_joint(torque_scale, "torque_scale", n, allow_zero=False)
        self.min_factor, self.max_factor = float(min_factor), float(max_factor)
        self._rng = np.random.default_rng(seed)
        self.actions = np.array([(p, d) for p in KP_STEPS for d in KD_STEPS])
        d = 4 * n + 2 + 4
        self.q_network = TanhNetwork([d, *hidden, 1], self._rng, 0.1)
        self._adam = [np.zeros(self.q_network.n_params), np.zeros(self.q_network.n_params), 0]
        self._inputs = np.empty((self.buffer_size, d))
        self._returns = np.empty(self.buffer_size)
        self._stored = 0
        self.learning = True
        self.losses: list[float] = []
        self.reset()

    def reset(self) -> None:
        """Start an episode from the initial gains."""
        self.kp, self.kd = self.kp0.copy(), self.kd0.copy()
        self._step = 0  # control calls this episode
        self._input: np.ndarray | None = None
        self._return = 0.0
        self._sub = 0.0
        self.schedule: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.feedback = np.zeros(self.n_joints)
        self.feedforward = np.zeros(self.n_joints)
        self._tau = np.zeros(self.n_joints)

    def _state(self, state: np.ndarray, reference: Reference) -> np.ndarray:
        n = self.n_joints
        q, dq = state[:n], state[n:]
        e_p, e_v = (reference.q - q) / self.e_s, (reference.dq - dq) / self.v_e
        mag = [np.sqrt(e_p @ e_p), np.sqrt(e_v @ e_v)]
        return np.concatenate([q / np.pi, dq / self.v_s, e_p, e_v, mag])

    def _next_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Gains after each action (25, n) each, clipped to the allowed band."""
        lo_p, hi_p = self.min_factor * self.kp0, self.max_factor * self.kp0
        lo_d, hi_d = self.min_factor * self.kd0, self.max_factor * self.kd0
        kp = np.clip(self.kp + self.actions[:, :1], lo_p, hi_p)
        kd = np.clip(self.kd + self.actions[:, 1:], lo_d, hi_d)
        return kp, kd

    def q_values(self, state: np.ndarray, reference: Reference) -> np.ndarray:
        """Q(s, a) (25,) at the current gains."""
        return self.q_network.forward(self._inputs_for(self._state(state, reference)))[:, 0]

    def _inputs_for(self, s: np.ndarray) -> np.ndarray:
        kp, kd = self._next_gains()
        acts = np.column_stack(
            [
                np.mean(kp / self.kp0, axis=1),
                np.mean(kd / self.kd0, axis=1),
                self.actions[:, 0] / 5.0,
                self.actions[:, 1],
            ]
        )
        return np.hstack([np.broadcast_to(s, (len(acts), s.size)), acts])

    def _reward(self, state: np.ndarray, reference: Reference, tau: np.ndarray) -> float:
        n = self.n_joints
        e_p = (reference.q - state[:n]) / self.e_s
        e_v = (reference.dq - state[n:]) / self.v_e
        r = np.exp(-e_p @ e_p) + np.exp(-e_v @ e_v)
        if self.torque_cost:
            u = tau / self.torque_scale
            r -= self.torque_cost * (u @ u) / n
        return float(r)

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        """The PD torque at the current gains; a DataError names a NaN, inf or complex state
        or reference (this controller runs simulated episodes, and learns from them)."""
        finite_inputs("QLearningGains", state, reference)
        # The decision clock counts calls, learning or not (frozen, the gains still move
        # every ``decision_steps`` steps, as during learning).
        decide = self._step % self.decision_steps == 0
        self._step += 1
        if decide:
            inputs = self._inputs_for(self._state(state, reference))
            if self.learning and self._rng.random() < self.epsilon:
                a = int(self._rng.integers(len(self.actions)))
            else:
                a = int(np.argmax(self.q_network.forward(inputs)[:, 0]))
            self._input, self._return, self._sub = inputs[a], 0.0, 0.0
            kp, kd = self._next_gains()
            self.kp, self.kd = kp[a], kd[a]
            self.schedule.append((t, self.kp.copy(), self.kd.copy()))
        n = self.n_joints
        tau = self.kp * (reference.q - state[:n]) + self.kd * (reference.dq - state[n:])
        self.feedback, self._tau = tau, tau
        return tau

    def observe(self, t: float, state: np.ndarray, reference: Reference) -> None:
        """Add r(s_{k+1}); at the end of a decision, store its return and train."""
        if not self.learning or self._input is None:
            return
        finite_inputs("QLearningGains", state, reference)  # a NaN reward would train Q on NaN
        self._sub += self._reward(state, reference, self._tau)
        if self._step % self.reward_every == 0:
            self._return += self._sub / self.reward_every
            self._sub = 0.0
        if self._step % self.decision_steps:
            return
        i = self._stored % self.buffer_size
        self._inputs[i], self._returns[i] = self._input, self._return
        self._stored += 1
        if self._stored >= self.batch_size:
            for _ in range(self.train_steps):
                self._train()

    def _train(self) -> None:
        size = min(self._stored, self.buffer_size)
        rows = self._rng.integers(0, size, self.batch_size)
        x, target = self._inputs[rows], self._returns[rows]
        err = self.q_network.forward(x)[:, 0] - target
        grad = self.q_network.gradient(x, err[:, None] / len(rows))
        self.losses.append(float(np.mean(err**2)))
        _adam(self.q_network, self._adam, grad, self.learning_rate)

    def update(self, episode: object) -> None:
        """Between episodes: decay the exploration."""
        if self.learning:
            self.epsilon = max(self.min_epsilon, self.epsilon * self.epsilon_decay)
