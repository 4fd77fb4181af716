"""Q-learning of PD gains in real time: the study's Algorithm 2.

Every ``decision_steps`` control steps the agent picks a gain increment
a = (a_p, a_d), a_p in {+5, +3, 0, -3, -5} and a_d in {+1, +0.5, 0, -0.5, -1}
(25 actions, the same increment on every joint, gains clipped to
[``min_factor``, ``max_factor``] times the initial gains), by

    a = argmax_a' Q(s, a'),  s = (q / pi, dq / v_s, e_p / e_s, e_v / v_e, Kp / Kp_0, Kd / Kd_0),

epsilon-greedy while learning; then PD with the new gains runs for the
``decision_steps`` steps and the target of Q(s, a) is their truncated return
(the study's five-term sum, no bootstrap)

    Q~ = sum_{i=0}^{4} r(s_i),   r(s) = exp(-||e_p / e_s||^2) + exp(-||e_v / v_e||^2)
         - torque_cost ||tau / tau_max||^2 / n.

(s, a, Q~) goes into a replay buffer, and after each decision one Adam step on a
random minibatch fits the network (squared error on the taken action's output).
Q is a tanh network with one output per action (the same function as a network
with the action as input, evaluated once per decision). The current gains are part
of the state, since the best increment depends on them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robomodel.control._mlp import TanhNetwork
from robomodel.control.base import Reference
from robomodel.errors import ConfigError

__all__ = ["QLearningGains"]

KP_STEPS = (5.0, 3.0, 0.0, -3.0, -5.0)
KD_STEPS = (1.0, 0.5, 0.0, -0.5, -1.0)


class QLearningGains:
    """PD whose gains a Q-network moves every few steps (Algorithm 2).

    Parameters
    ----------
    kp, kd : the initial gains (per joint); every episode starts from them.
    n_joints : n.
    decision_steps : control steps per decision (the truncated return's length).
    hidden : hidden layer sizes of the Q network.
    epsilon, epsilon_decay, min_epsilon : exploration, decayed once per episode.
    learning_rate : Adam step size.
    batch_size, buffer_size : replay minibatch and capacity.
    error_scale : (e_s, v_e, v_s) in rad, rad/s, rad/s: the errors are divided by
        them in the reward and the state (the study's reward on raw radians is flat).
    torque_cost : weight of the normalised squared torque in the reward (0: the study).
    torque_limit : tau_max per joint, for the torque cost.
    min_factor, max_factor : the gains stay within these multiples of the initial ones.
    seed : seeds the network, exploration and minibatches.

    Attributes
    ----------
    kp, kd : the current gains; ``schedule`` the (t, Kp, Kd) of the last episode.
    """

    def __init__(
        self,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        n_joints: int,
        *,
        decision_steps: int = 5,
        hidden: Sequence[int] = (32,),
        epsilon: float = 0.3,
        epsilon_decay: float = 0.95,
        min_epsilon: float = 0.02,
        learning_rate: float = 1e-3,
        batch_size: int = 32,
        buffer_size: int = 20000,
        error_scale: Sequence[float] = (0.05, 0.5, 2.0),
        torque_cost: float = 0.0,
        torque_limit: float | Sequence[float] = 1.0,
        min_factor: float = 0.5,
        max_factor: float = 5.0,
        seed: int | None = 0,
    ) -> None:
        n = int(n_joints)
        self.kp0 = np.broadcast_to(np.asarray(kp, dtype=np.float64), (n,)).copy()
        self.kd0 = np.broadcast_to(np.asarray(kd, dtype=np.float64), (n,)).copy()
        if np.any(self.kp0 <= 0) or np.any(self.kd0 <= 0):
            raise ConfigError("the initial gains must be positive")
        if int(decision_steps) < 1 or int(batch_size) < 1 or int(buffer_size) < int(batch_size):
            raise ConfigError("need decision_steps >= 1 and buffer_size >= batch_size >= 1")
        if not (0 <= min_epsilon <= epsilon <= 1 and 0 < epsilon_decay <= 1):
            raise ConfigError("need 0 <= min_epsilon <= epsilon <= 1 and 0 < epsilon_decay <= 1")
        if len(error_scale) != 3 or any(s <= 0 for s in error_scale):
            raise ConfigError(f"error_scale must be three positive scales, got {error_scale}")
        if torque_cost < 0 or not 0 < min_factor <= 1 <= max_factor:
            raise ConfigError("need torque_cost >= 0 and 0 < min_factor <= 1 <= max_factor")
        self.n_joints = n
        self.decision_steps = int(decision_steps)
        self.epsilon, self.epsilon_decay, self.min_epsilon = epsilon, epsilon_decay, min_epsilon
        self.learning_rate = float(learning_rate)
        self.batch_size, self.buffer_size = int(batch_size), int(buffer_size)
        self.e_s, self.v_e, self.v_s = (float(s) for s in error_scale)
        self.torque_cost = float(torque_cost)
        self.torque_limit = np.broadcast_to(np.asarray(torque_limit, dtype=np.float64), (n,))
        self.min_factor, self.max_factor = float(min_factor), float(max_factor)
        self._rng = np.random.default_rng(seed)
        self.actions = np.array([(p, d) for p in KP_STEPS for d in KD_STEPS])
        self.q_network = TanhNetwork([4 * n + 2, *hidden, len(self.actions)], self._rng, 0.1)
        self._adam_m = np.zeros(self.q_network.n_params)
        self._adam_v = np.zeros(self.q_network.n_params)
        self._adam_t = 0
        d = 4 * n + 2
        self._states = np.empty((self.buffer_size, d))
        self._actions = np.empty(self.buffer_size, dtype=np.int64)
        self._returns = np.empty(self.buffer_size)
        self._stored = 0
        self.learning = True
        self.losses: list[float] = []
        self.reset()

    def reset(self) -> None:
        """Start an episode from the initial gains."""
        self.kp, self.kd = self.kp0.copy(), self.kd0.copy()
        self._step = 0
        self._state: np.ndarray | None = None
        self._action = 0
        self._return = 0.0
        self.schedule: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.feedback = np.zeros(self.n_joints)
        self.feedforward = np.zeros(self.n_joints)

    def end_episode(self) -> None:
        """Decay the exploration (called by ``update``)."""
        self.epsilon = max(self.min_epsilon, self.epsilon * self.epsilon_decay)

    def _features(self, state: np.ndarray, reference: Reference) -> np.ndarray:
        n = self.n_joints
        q, dq = state[:n], state[n:]
        return np.concatenate(
            [
                q / np.pi,
                dq / self.v_s,
                (reference.q - q) / self.e_s,
                (reference.dq - dq) / self.v_e,
                [np.mean(self.kp / self.kp0), np.mean(self.kd / self.kd0)],
            ]
        )

    def _reward(self, state: np.ndarray, reference: Reference, tau: np.ndarray) -> float:
        n = self.n_joints
        e_p = (reference.q - state[:n]) / self.e_s
        e_v = (reference.dq - state[n:]) / self.v_e
        r = np.exp(-e_p @ e_p) + np.exp(-e_v @ e_v)
        if self.torque_cost:
            u = tau / self.torque_limit
            r -= self.torque_cost * (u @ u) / n
        return float(r)

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        # The decision clock counts calls, learning or not (frozen, the gains still move
        # every ``decision_steps`` steps, as during learning).
        decide = self._step % self.decision_steps == 0
        self._step += 1
        if decide:
            s = self._features(state, reference)
            explore = self.learning and self._rng.random() < self.epsilon
            if explore:
                a = int(self._rng.integers(len(self.actions)))
            else:
                a = int(np.argmax(self.q_network.forward(s)))
            self._state, self._action, self._return = s, a, 0.0
            dp, dd = self.actions[a]
            self.kp = np.clip(self.kp + dp, self.min_factor * self.kp0, self.max_factor * self.kp0)
            self.kd = np.clip(self.kd + dd, self.min_factor * self.kd0, self.max_factor * self.kd0)
            self.schedule.append((t, self.kp.copy(), self.kd.copy()))
        n = self.n_joints
        tau = self.kp * (reference.q - state[:n]) + self.kd * (reference.dq - state[n:])
        self.feedback, self._tau = tau, tau
        return tau

    def observe(self, t: float, state: np.ndarray, reference: Reference) -> None:
        """Add r(s_{k+1}); after ``decision_steps`` of them, store and train."""
        if not self.learning or self._state is None:
            return
        self._return += self._reward(state, reference, self._tau)
        if self._step % self.decision_steps:
            return
        i = self._stored % self.buffer_size
        self._states[i], self._actions[i], self._returns[i] = (
            self._state,
            self._action,
            self._return,
        )
        self._stored += 1
        if self._stored >= self.batch_size:
            self._train()

    def _train(self) -> None:
        size = min(self._stored, self.buffer_size)
        rows = self._rng.integers(0, size, self.batch_size)
        x, a, target = self._states[rows], self._actions[rows], self._returns[rows]
        q = self.q_network.forward(x)
        err = q[np.arange(len(rows)), a] - target
        dy = np.zeros_like(q)
        dy[np.arange(len(rows)), a] = err / len(rows)
        grad = self.q_network.gradient(x, dy)
        self.losses.append(float(np.mean(err**2)))
        # Adam.
        b1, b2 = 0.9, 0.999
        self._adam_t += 1
        self._adam_m = b1 * self._adam_m + (1 - b1) * grad
        self._adam_v = b2 * self._adam_v + (1 - b2) * grad**2
        m_hat = self._adam_m / (1 - b1**self._adam_t)
        v_hat = self._adam_v / (1 - b2**self._adam_t)
        self.q_network.params -= self.learning_rate * m_hat / (np.sqrt(v_hat) + 1e-8)

    def update(self, episode: object) -> None:
        """Between episodes: decay the exploration."""
        if self.learning:
            self.end_episode()
