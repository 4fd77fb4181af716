"""Neuro-evolution beside PD: the study's Algorithm 1, one trial per episode on one robot.

    tau = Kp e_p + Kd e_v + N_w(q / q_s, dq / v_s, e_p / e_s, e_v / v_e) * tau_s,

with N_w a network of two tanh hidden layers and a linear output (about 150 weights).
The weights evolve one episode at a time by a (1+1) strategy whose fitness is the
episode's integrated error E (lower is better):

1. try w = w_best + d, with d = sigma_k * S * N(0, I) a fresh Gaussian direction;
2. if E < E_best, keep w (w_best <- w) and try the same direction again next episode;
3. otherwise try w_best + d / 2, the same direction at half the step, and if that
   fails as well, go back to 1;
4. sigma_k = max(sigma_min, sigma_0 * decay^k) falls exponentially with the episode k
   (large steps first, to leave poor basins).

With ``on_failure="mirror"`` (the default, ours) a fresh direction that fails is tried
the other way, w_best - d, before a new one is drawn (mirrored sampling; Brockhoff et al.
2010): where E is smooth, one of E(w + d) and E(w - d) is below E(w) unless the step
overshoots both ways, so a failure costs at most one more episode and carries information.
A repeated direction that fails still goes to d / 2 as in step 3; ``on_failure="half"``
is the study's rule for fresh directions too.

S is the noise's shape, diagonal: 1 on the output layer, ``hidden_step`` on the hidden
layers (their effect on the torque is multiplied by the output weights, so at equal steps
they would dominate every trial once the output layer has grown).

The network starts with a zero output layer, so the first episode is PD alone and
E_best starts at PD's error.

A NaN, inf or complex state or reference raises a DataError naming it (the PD part
checks them first; see :mod:`robomodel.control.base`); an episode whose integrated
error is not finite counts as a failed trial.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robomodel.control._mlp import TanhNetwork
from robomodel.control.base import Reference, per_joint
from robomodel.control.pd import PD
from robomodel.errors import ConfigError
from robomodel.types import EpisodeLike

__all__ = ["NeuroEvolution", "Trial"]

MODES = ("first", "new", "mirror", "repeat", "half")
FAILURE_RULES = ("mirror", "half")


@dataclass(frozen=True)
class Trial:
    """One episode of the search: how its weights came about and what they scored.

    ``mode``: ``first`` (the initial weights: PD alone), ``new`` (w_best + a fresh d),
    ``mirror`` (w_best - d after a fresh d failed), ``repeat`` (the last accepted d
    again) or ``half`` (w_best + d / 2 after a failure);
    ``sigma`` the step sigma_k the trial's direction was drawn with.
    """

    error: float
    accepted: bool
    mode: str
    sigma: float


class NeuroEvolution:
    """PD plus an evolved tanh network (Algorithm 1 of the intelligent-control study).

    Parameters
    ----------
    kp, kd : PD gains, a scalar or one per joint.
    n_joints : n; the network has 4n inputs and n outputs.
    hidden : sizes of the two hidden layers; (8, 6) gives 140 weights on a 2R arm,
        (8, 5) 167 on a 3R arm.
    torque_scale : tau_s (N m), per joint, the torque of a unit network output.
    step, decay, min_step : sigma_0, the per-episode decay and the floor of sigma.
    hidden_step : the hidden layers' share of the step (the output layer's is 1).
    on_failure : what follows a fresh direction that failed: ``"mirror"`` (try -d) or
        ``"half"`` (the study's d / 2). On anthropomorphic-3r's train trajectory 0, seeds
        1-6, 70 episodes: best 0.27-0.45 of PD (mean 0.34) with ``"mirror"``, 0.33-0.62
        (mean 0.44) with ``"half"``.
    input_scale : (q_s, v_s, e_s, v_e), the scales (rad, rad/s, rad, rad/s) that divide
        q, dq, e_p and e_v. The defaults make the network an error-feedback network first
        (a unit input is an error of 0.025 rad or 0.075 rad/s, the size of PD's tracking
        errors) with the state as a weak modulation (a unit input is 10 rad or 10 rad/s).
    seed : seeds the initial hidden weights and the directions.

    Attributes
    ----------
    best_error : E_best; ``best`` the weights that achieved it; ``trials`` one
        :class:`Trial` per episode.
    """

    def __init__(
        self,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        n_joints: int,
        *,
        hidden: Sequence[int] = (8, 6),
        torque_scale: float | Sequence[float] = 1.0,
        step: float = 0.4,
        decay: float = 0.985,
        min_step: float = 0.02,
        hidden_step: float = 0.3,
        on_failure: str = "mirror",
        input_scale: Sequence[float] = (10.0, 10.0, 0.025, 0.075),
        seed: int | None = 0,
    ) -> None:
        if len(hidden) < 1 or any(int(h) < 1 for h in hidden):
            raise ConfigError(f"hidden must be positive layer sizes, got {hidden}")
        if not (0 < step < np.inf and 0 < decay <= 1 and 0 <= min_step < np.inf):
            raise ConfigError("need step > 0, 0 < decay <= 1 and min_step >= 0")
        if on_failure not in FAILURE_RULES:
            raise ConfigError(f"on_failure must be one of {FAILURE_RULES}, got {on_failure!r}")
        if not 0 <= hidden_step < np.inf:
            raise ConfigError(f"hidden_step must be >= 0, got {hidden_step}")
        if len(input_scale) != 4 or any(not s > 0 for s in input_scale):
            raise ConfigError(
                f"input_scale must be four positive scales (q, dq, e_p, e_v), got {input_scale}"
            )
        n = int(n_joints)
        self.pd = PD(kp, kd, n_joints=n)
        self.n_joints = n
        self.torque_scale = per_joint(torque_scale, "torque_scale", n)
        self.step, self.decay, self.min_step = float(step), float(decay), float(min_step)
        self.hidden_step = float(hidden_step)
        self.on_failure = on_failure
        self.input_scale = tuple(float(s) for s in input_scale)
        self._rng = np.random.default_rng(seed)
        self.network = TanhNetwork([4 * n, *hidden, n], self._rng, output_scale=0.0)
        self.best = self.network.params.copy()
        self.best_error = np.inf
        self._inv_scale = 1.0 / np.repeat(self.input_scale, n)
        shape = [np.full(o * i + o, self.hidden_step) for o, i in self.network.shapes[:-1]]
        o, i = self.network.shapes[-1]
        self._shape = np.concatenate([*shape, np.ones(o * i + o)])
        self._direction = np.zeros_like(self.best)
        self._mode = "first"
        self._sigma_tried = 0.0
        self.episodes = 0
        self.trials: list[Trial] = []
        self.learning = True
        self.feedback = np.zeros(n)
        self.feedforward = np.zeros(n)

    @property
    def sigma(self) -> float:
        """The current step sigma_k."""
        return max(self.min_step, self.step * self.decay**self.episodes)

    def acceptance(self) -> dict[str, tuple[int, int]]:
        """(tried, accepted) per mode over the trials so far."""
        out = {m: (0, 0) for m in MODES}
        for trial in self.trials:
            tried, accepted = out[trial.mode]
            out[trial.mode] = (tried + 1, accepted + int(trial.accepted))
        return out

    def reset(self) -> None:
        """Start an episode with the weights being tried."""

    def network_input(self, state: np.ndarray, reference: Reference) -> np.ndarray:
        """The network's input (q / q_s, dq / v_s, e_p / e_s, e_v / v_e)."""
        n = self.n_joints
        q, dq = state[:n], state[n:]
        return np.concatenate([q, dq, reference.q - q, reference.dq - dq]) * self._inv_scale

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        self.feedback = self.pd(t, state, reference)  # first: PD refuses a non-finite input
        self.feedforward = self.network.forward(self.network_input(state, reference))
        self.feedforward *= self.torque_scale
        return self.feedback + self.feedforward

    def update(self, episode: EpisodeLike) -> None:
        """Judge the weights just tried by the episode's integrated error; pick the next."""
        if not self.learning:
            return
        error = float(episode.metrics["integrated_error"])
        improved = error < self.best_error
        self.trials.append(Trial(error, improved, self._mode, self._sigma_tried))
        if improved:
            self.best_error = error
            self.best = self.network.params.copy()
        self.episodes += 1
        if improved and self._mode != "first":
            self._mode = "repeat"
        elif self._mode == "new" and not improved and self.on_failure == "mirror":
            self._mode, self._direction = "mirror", -self._direction
        elif self._mode in ("new", "repeat") and not improved:
            self._mode, self._direction = "half", self._direction / 2
        else:
            self._mode = "new"
            self._sigma_tried = self.sigma
            noise = self._rng.standard_normal(self.best.size)
            self._direction = self._sigma_tried * self._shape * noise
        self.network.params = self.best + self._direction

    def use_best(self) -> None:
        """Run the best weights found (for evaluation with ``learning = False``)."""
        self.network.params = self.best.copy()
