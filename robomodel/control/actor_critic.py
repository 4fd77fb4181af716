"""Actor-critic per joint on normalised Gaussian RBFs: the study's Algorithm 3.

Each joint j has its own actor and critic, both linear in a G x G grid of
normalised Gaussian radial basis functions over that joint's (e_p, e_v):

    psi_i(x) = exp(-||(x - mu_i) / sigma||^2 / 2) / sum_k exp(-||(x - mu_k) / sigma||^2 / 2),
    V_j(x) = theta_j^T psi(x),   pi_j(x) = phi_j^T psi(x).

Every ``period`` control steps (a decision), joint j applies the torque
u_j = Kp e_p + Kd e_v + a_j with a_j = pi_j(x) + delta_j, delta_j ~ N(0, tau_j^2),
held until the next decision, and learns from the transition with the reward
r_j = exp(-(e_p / e_s)^2) + exp(-(e_v / v_e)^2) (the study's eq. 1 per joint,
errors scaled):

    e_td = r_j(x') + gamma V_j(x') - V_j(x),
    omega <- gamma lambda omega + psi(x),     theta_j <- theta_j + alpha_c e_td omega,
    phi_j <- phi_j + alpha_a e_td delta_j psi(x).

The action is clipped to +- ``max_action`` per joint; ``exploration`` tau decays per
episode.

A NaN, inf or complex state or reference raises a DataError naming it, before anything
is learned from it (see :mod:`robomodel.control.base`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robomodel.control.base import Reference, finite_inputs, per_joint
from robomodel.control.pd import PD
from robomodel.errors import ConfigError

__all__ = ["ActorCritic"]


class ActorCritic:
    """PD plus one RBF actor-critic per joint (Algorithm 3 of the intelligent-control study).

    Parameters
    ----------
    kp, kd : PD gains.
    n_joints : n.
    grid : G, RBFs per axis (G^2 per joint).
    error_range : (e_max, v_max): the centres span [-e_max, e_max] x [-v_max, v_max]
        (rad, rad/s); the widths are the grid spacing.
    period : control steps per decision (10: decisions at 100 Hz under a 1 kHz loop).
    gamma, trace : the discount per decision and the trace decay lambda.
    critic_rate, actor_rate : alpha_c and alpha_a.
    exploration : tau per joint (N m) at the first episode; ``exploration_decay`` per
        episode.
    max_action : |a_j| bound per joint (N m).
    error_scale : (e_s, v_e) of the reward.
    seed : seeds the exploration.
    """

    def __init__(
        self,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        n_joints: int,
        *,
        grid: int = 7,
        error_range: Sequence[float] = (0.15, 1.0),
        period: int = 10,
        gamma: float = 0.95,
        trace: float = 0.8,
        critic_rate: float = 0.1,
        actor_rate: float = 0.2,
        exploration: float | Sequence[float] = 0.5,
        exploration_decay: float = 0.98,
        max_action: float | Sequence[float] = 5.0,
        error_scale: Sequence[float] = (0.1, 0.15),
        seed: int | None = 0,
    ) -> None:
        n = int(n_joints)
        if int(grid) < 2 or int(period) < 1:
            raise ConfigError("need grid >= 2 and period >= 1")
        rates_ok = all(np.isfinite(r) and r > 0 for r in (critic_rate, actor_rate))
        if not (0 <= gamma < 1 and 0 <= trace <= 1 and rates_ok):
            raise ConfigError("need 0 <= gamma < 1, 0 <= trace <= 1 and positive rates")
        if len(error_range) != 2 or not all(np.isfinite(e) and e > 0 for e in error_range):
            raise ConfigError(f"error_range must be two positive numbers, got {error_range}")
        if len(error_scale) != 2 or not all(np.isfinite(e) and e > 0 for e in error_scale):
            raise ConfigError(f"error_scale must be two positive numbers, got {error_scale}")
        self.pd = PD(kp, kd, n_joints=n)
        self.n_joints, self.grid, self.period = n, int(grid), int(period)
        self.gamma, self.trace = float(gamma), float(trace)
        self.critic_rate, self.actor_rate = float(critic_rate), float(actor_rate)
        self.exploration = per_joint(exploration, "exploration", n)
        if not 0 < exploration_decay <= 1:
            raise ConfigError(f"exploration_decay must be in (0, 1], got {exploration_decay}")
        self.exploration_decay = float(exploration_decay)
        self.max_action = per_joint(max_action, "max_action", n)
        self.e_s, self.v_e = (float(s) for s in error_scale)
        e_max, v_max = error_range
        g = self.grid
        cp, cv = np.meshgrid(np.linspace(-e_max, e_max, g), np.linspace(-v_max, v_max, g))
        self.centres = np.column_stack([cp.ravel(), cv.ravel()])  # (G^2, 2)
        self.widths = np.array([2 * e_max / (g - 1), 2 * v_max / (g - 1)])
        self.critic = np.zeros((n, g * g))
        self.actor = np.zeros((n, g * g))
        self._rng = np.random.default_rng(seed)
        self.learning = True
        self.td_errors: list[float] = []
        self.reset()

    def features(self, e_p: np.ndarray, e_v: np.ndarray) -> np.ndarray:
        """psi (n, G^2): the normalised RBFs of every joint's (e_p, e_v)."""
        x = np.column_stack([e_p, e_v])  # (n, 2)
        d = (x[:, None, :] - self.centres[None]) / self.widths
        act = np.exp(-0.5 * np.sum(d * d, axis=2))
        return act / (np.sum(act, axis=1, keepdims=True) + 1e-300)

    def reset(self) -> None:
        """Start an episode: traces cleared, the actor and critic kept."""
        n = self.n_joints
        self._traces = np.zeros((n, self.grid**2))
        self._psi: np.ndarray | None = None
        self._noise = np.zeros(n)
        self._action = np.zeros(n)
        self._step = 0  # control calls this episode
        self.decisions = 0
        self._reward_sum = np.zeros(n)
        self.feedback = np.zeros(n)
        self.feedforward = np.zeros(n)

    def _errors(self, state: np.ndarray, reference: Reference) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_joints
        return reference.q - state[:n], reference.dq - state[n:]

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        finite_inputs("ActorCritic", state, reference)  # before the critic learns from it
        # The decision clock counts calls, learning or not: frozen, the policy still acts
        # every ``period`` steps, as it learned to.
        decide = self._step % self.period == 0
        self._step += 1
        if decide:
            e_p, e_v = self._errors(state, reference)
            psi = self.features(e_p, e_v)
            if self.learning and self._psi is not None:
                self._learn(psi)
            self._psi = psi
            mean = np.sum(self.actor * psi, axis=1)
            self._noise = (
                self.exploration * self._rng.standard_normal(self.n_joints)
                if self.learning
                else np.zeros(self.n_joints)
            )
            self._action = np.clip(mean + self._noise, -self.max_action, self.max_action)
            self.decisions += 1
            self._reward_sum[:] = 0.0
        self.feedback = self.pd(t, state, reference)
        self.feedforward = self._action
        return self.feedback + self._action

    def observe(self, t: float, state: np.ndarray, reference: Reference) -> None:
        """Accumulate r(s_{k+1}) over the decision (its mean is the transition's reward)."""
        finite_inputs("ActorCritic", state, reference)
        e_p, e_v = self._errors(state, reference)
        self._reward_sum += np.exp(-((e_p / self.e_s) ** 2)) + np.exp(-((e_v / self.v_e) ** 2))

    def _learn(self, psi_next: np.ndarray) -> None:
        psi = self._psi
        reward = self._reward_sum / self.period
        v = np.sum(self.critic * psi, axis=1)
        v_next = np.sum(self.critic * psi_next, axis=1)
        td = reward + self.gamma * v_next - v
        self._traces = self.gamma * self.trace * self._traces + psi
        self.critic += self.critic_rate * td[:, None] * self._traces
        self.actor += self.actor_rate * (td * self._noise)[:, None] * psi
        self.td_errors.append(float(np.mean(np.abs(td))))

    def update(self, episode: object) -> None:
        """Between episodes: decay the exploration."""
        if self.learning:
            self.exploration *= self.exploration_decay
