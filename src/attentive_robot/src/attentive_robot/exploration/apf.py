"""The artificial potential function (APF) of the visual exploration (thesis eq. 2.1-2.3, docs/design.md, gap 3).

phi(f) = sum_l w~_l * exp(-d(f, mu_l)^2 / (2 rho_l^2)),  w~_l = w_l / sum_k w_k,  w_l = 1 / (exp(|tilt_l|) * a_l)

- f, mu_l = (pan, tilt) in radians; d = the great-circle distance on S^2 (geometry.angular_distance), so the
  potential is the same on the sphere wherever the candidate sits, also at high tilt where pan degrees shrink;
  rho_l = the angular radius of the candidate's enclosing disk (rad); a_l = its solid angle (sr).
- Normalisation: every Gaussian is <= 1, so the weighted sum is at most the weight sum; dividing by it puts phi in
  [0, 1] for every candidate set (phi = 1 only where all candidates coincide). It scales phi, not its critical
  points, and the default (mean-shift-scaled) ascent is invariant to it; the peak is below 1 when candidates
  are apart, so an image for display may want rescaling by its own maximum.
- gradient() is the exact derivative of value() with respect to (pan, tilt) coordinates.

The ascent (eq. 2.1, discretised) reaches a critical point of phi inside the pan/tilt limits: the next fixation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from apes_common.geometry import angular_distance

if TYPE_CHECKING:
    from attentive_robot.exploration.explorer import ExplorerParams

# cos^2(tilt) floor of the metric correction: keeps pan steps finite at the poles (|tilt| > ~84 deg).
_MIN_COS2 = 1e-2
# Grid points x candidates evaluated at once by value()/gradient() (bounds memory for large images).
_CHUNK = 1 << 20


@dataclass(frozen=True, eq=False)
class Candidates:
    """Object candidates as the APF sees them (the ObjectCandidate message's geometric fields).

    directions: (N, 2) centroid viewing directions (pan, tilt), rad; angular_radius: (N,) rho, rad, > 0;
    solid_angle: (N,) a, sr, > 0; ids: (N,) track ids (default 0..N-1).
    """

    directions: np.ndarray
    angular_radius: np.ndarray
    solid_angle: np.ndarray
    ids: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        d = np.asarray(self.directions, dtype=float).reshape(-1, 2)
        n = len(d)
        rho = np.asarray(self.angular_radius, dtype=float).reshape(-1)
        a = np.asarray(self.solid_angle, dtype=float).reshape(-1)
        ids = np.arange(n) if self.ids is None else np.asarray(self.ids).reshape(-1).astype(np.int64)
        if not (len(rho) == len(a) == len(ids) == n):
            raise ValueError(
                f"candidate arrays differ in length: directions {n}, angular_radius {len(rho)}, "
                f"solid_angle {len(a)}, ids {len(ids)}"
            )
        if not np.all(np.isfinite(d)):
            raise ValueError("candidate directions must be finite")
        if not np.all(np.isfinite(rho) & (rho > 0)):
            raise ValueError("candidate angular_radius must be finite and > 0")
        if not np.all(np.isfinite(a) & (a > 0)):
            raise ValueError("candidate solid_angle must be finite and > 0")
        for name, value in (("directions", d), ("angular_radius", rho), ("solid_angle", a), ("ids", ids)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def empty(cls) -> Candidates:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return len(self.directions)

    def subset(self, mask) -> Candidates:
        """The candidates where mask (bool, (N,)) is true."""
        mask = np.asarray(mask, dtype=bool)
        return Candidates(self.directions[mask], self.angular_radius[mask], self.solid_angle[mask], self.ids[mask])


# What a candidate's geometry may be: a direction on the sphere, an extent from about a pixel to the whole sphere
# (rho or a closer to 0 overflows 1 / rho^2 and 1 / a into NaN targets).
CANDIDATE_RANGES = {
    "pan": (-math.pi, math.pi),
    "tilt": (-math.pi / 2, math.pi / 2),
    "angular_radius": (1e-6, math.pi),
    "solid_angle": (1e-12, 4 * math.pi),
}


def usable_candidate(pan: float, tilt: float, angular_radius: float, solid_angle: float) -> bool:
    """Each within CANDIDATE_RANGES (NaN is not): what a candidate from a message must be for the APF."""
    values = {"pan": pan, "tilt": tilt, "angular_radius": angular_radius, "solid_angle": solid_angle}
    return all(lo <= values[k] <= hi for k, (lo, hi) in CANDIDATE_RANGES.items())


def candidate_weights(tilt, solid_angle) -> np.ndarray:
    """Unnormalised weights w = 1 / (exp(|tilt|) * a): near-horizon and small candidates weigh more."""
    return 1.0 / (np.exp(np.abs(np.asarray(tilt, dtype=float))) * np.asarray(solid_angle, dtype=float))


def inhibited_mask(directions, fixations, radius: float) -> np.ndarray:
    """Eq. 2.2: True for each direction within radius (rad, inclusive: N_eps is closed) of ANY past fixation."""
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    fx = np.asarray(fixations, dtype=float).reshape(-1, 2)
    if len(d) == 0 or len(fx) == 0:
        return np.zeros(len(d), dtype=bool)
    dist = angular_distance(d[:, None, 0], d[:, None, 1], fx[None, :, 0], fx[None, :, 1])
    return np.any(dist <= radius, axis=1)


@dataclass(frozen=True, eq=False)
class AscentResult:
    """Where an ascent stopped. reason: 'step' (step < tol: a critical point, possibly on a field limit),
    'gradient' (gradient norm below grad_tol), 'iterations' (iteration bound hit), 'empty' (no candidates)."""

    pan: float
    tilt: float
    value: float
    iterations: int
    reason: str
    path: np.ndarray  # (iterations + 1, 2) iterates, start first: the movement of Fig. 2.3(b)

    @property
    def converged(self) -> bool:
        return self.reason in ("step", "gradient", "empty")

    @property
    def direction(self) -> tuple[float, float]:
        return (self.pan, self.tilt)


class PotentialField:
    """phi over the viewing sphere for one candidate set (build it from the UNINHIBITED candidates)."""

    def __init__(self, candidates: Candidates):
        self.candidates = candidates
        self._mu = candidates.directions
        self._inv_2rho2 = 1.0 / (2.0 * candidates.angular_radius**2)
        # log-domain normalised weights: 1/a spans orders of magnitude and must neither overflow nor underflow.
        logw = -np.abs(self._mu[:, 1]) - np.log(candidates.solid_angle)
        if len(logw):
            logw = logw - (logw.max() + np.log(np.sum(np.exp(logw - logw.max()))))
        self.log_weights = logw
        self.weights = np.exp(logw)

    def __len__(self) -> int:
        return len(self.candidates)

    # -- value and gradient -------------------------------------------------------------------------------------
    def _terms(self, pan: np.ndarray, tilt: np.ndarray):
        """Per-candidate pieces on (M,) points: d^2 and its gradient (M, N, 2)."""
        mp, mt = self._mu[None, :, 0], self._mu[None, :, 1]
        p, t = pan[:, None], tilt[:, None]
        d = angular_distance(p, t, mp, mt)
        dp, dt = mp - p, mt - t
        cos_mt = np.cos(mt)
        # s = haversine of d, d = 2 asin(sqrt s); d(d^2)/ds = 4 d / sin d = 4 / sinc(d / pi), finite at d = 0.
        k = 4.0 / np.sinc(np.minimum(d / math.pi, 1.0 - 1e-9))
        ds_dp = -0.5 * np.cos(t) * cos_mt * np.sin(dp)
        ds_dt = -0.5 * np.sin(dt) - np.sin(t) * cos_mt * np.sin(dp / 2.0) ** 2
        grad_d2 = np.stack([k * ds_dp, k * ds_dt], axis=-1)
        return d * d, grad_d2

    def _chunks(self, pan, tilt):
        pan, tilt = np.broadcast_arrays(np.asarray(pan, dtype=float), np.asarray(tilt, dtype=float))
        shape = pan.shape
        flat_p, flat_t = pan.reshape(-1), tilt.reshape(-1)
        step = max(1, _CHUNK // max(1, len(self)))
        return shape, [(flat_p[i : i + step], flat_t[i : i + step]) for i in range(0, flat_p.size, step)]

    def value(self, pan, tilt) -> np.ndarray:
        """phi at the directions (broadcast arrays, rad), in [0, 1]; 0 everywhere without candidates."""
        shape, chunks = self._chunks(pan, tilt)
        if len(self) == 0:
            return np.zeros(shape)
        mp, mt = self._mu[None, :, 0], self._mu[None, :, 1]
        out = [
            np.exp(self.log_weights - angular_distance(p[:, None], t[:, None], mp, mt) ** 2 * self._inv_2rho2).sum(1)
            for p, t in chunks
        ]
        # At most 1 by construction; the sum of exponentials can round to 1 + 2e-16 where candidates coincide.
        return np.minimum(np.concatenate(out).reshape(shape), 1.0) if out else np.zeros(shape)

    def gradient(self, pan, tilt) -> np.ndarray:
        """(d phi / d pan, d phi / d tilt) at the directions, shape (..., 2): the exact derivative of value()."""
        shape, chunks = self._chunks(pan, tilt)
        if len(self) == 0:
            return np.zeros(shape + (2,))
        out = []
        for p, t in chunks:
            d2, gd2 = self._terms(p, t)
            c = np.exp(self.log_weights - d2 * self._inv_2rho2) * -self._inv_2rho2
            out.append(np.einsum("mn,mnk->mk", c, gd2))
        return np.concatenate(out).reshape(shape + (2,)) if out else np.zeros(shape + (2,))

    def _scaled_direction(self, pan: float, tilt: float) -> np.ndarray:
        """The mean-shift step: M grad(log phi) / sum_l(r_l / rho_l^2), with r the responsibilities (softmax of
        the log terms) and M = diag(1 / cos^2 tilt, 1) the sphere's metric in pan/tilt.

        It is grad(phi) times a positive diagonal matrix, so it climbs phi and stops at the same critical points
        as eq. 2.1; unlike a fixed gain it needs no retuning for the candidates' rho and weights, takes the
        exact step to an isolated candidate with gain 1 (flat limit), and still points somewhere where phi
        underflows to 0 far from every candidate (computed in the log domain)."""
        d2, gd2 = self._terms(np.array([pan]), np.array([tilt]))
        logt = self.log_weights - d2[0] * self._inv_2rho2
        r = np.exp(logt - logt.max())
        r /= r.sum()
        glog = (r * -self._inv_2rho2) @ gd2[0]
        precision = float(np.sum(r * 2.0 * self._inv_2rho2))  # sum r_l / rho_l^2
        glog[0] /= max(math.cos(tilt) ** 2, _MIN_COS2)
        return glog / precision

    # -- ascent -------------------------------------------------------------------------------------------------
    def ascend(
        self,
        start,
        params: ExplorerParams | None = None,
        *,
        gain: float | None = None,
        max_step: float | None = None,
        tol: float | None = None,
        max_iterations: int | None = None,
        grad_tol: float = 0.0,
        pan_limits: tuple[float, float] | None = None,
        tilt_limits: tuple[float, float] | None = None,
        scaled: bool | None = None,
    ) -> AscentResult:
        """Gradient ascent from start = (pan, tilt) (rad) to a critical point of phi within the limits.

        The settings are the explorer's (params: ExplorerParams' gain, max_step_deg, tol_deg, max_iterations,
        pan_limits_deg, tilt_limits_deg and scaled_ascent; None: the shipped ones); a keyword given here replaces
        its setting, angles in rad.

        Each iteration: step = gain * direction, where direction is the mean-shift-scaled gradient
        (scaled=True, gain dimensionless, 1 = full mean-shift step) or the plain gradient of eq. 2.1
        (scaled=False, gain in rad per unit gradient); the step's length on the sphere is bounded by max_step
        (rad); the new point is clipped to the pan/tilt limits (a projected ascent: it slides along a limit and
        stops against it). Stops when the clipped step is shorter than tol (rad), when the direction's norm is
        below grad_tol, or after max_iterations. Deterministic; never NaN for finite inputs.
        """
        if params is None:
            from attentive_robot.exploration.explorer import ExplorerParams  # explorer.py imports this module

            params = ExplorerParams()
        gain = params.gain if gain is None else gain
        max_step = math.radians(params.max_step_deg) if max_step is None else max_step
        tol = math.radians(params.tol_deg) if tol is None else tol
        max_iterations = params.max_iterations if max_iterations is None else max_iterations
        pan_limits = params.pan_limits if pan_limits is None else pan_limits
        tilt_limits = params.tilt_limits if tilt_limits is None else tilt_limits
        scaled = params.scaled_ascent if scaled is None else scaled
        if gain <= 0 or max_step <= 0 or tol <= 0 or max_iterations < 0:
            raise ValueError("gain, max_step and tol must be > 0 and max_iterations >= 0")
        p = float(np.clip(start[0], *pan_limits))
        t = float(np.clip(start[1], *tilt_limits))
        path = [(p, t)]
        if len(self) == 0:
            return AscentResult(p, t, 0.0, 0, "empty", np.array(path))
        reason = "iterations"
        for _ in range(max_iterations):
            g = self._scaled_direction(p, t) if scaled else self.gradient(p, t)
            step = gain * g
            if float(np.hypot(g[0] * math.cos(t), g[1])) <= grad_tol:
                reason = "gradient"
                break
            length = float(np.hypot(step[0] * math.cos(t), step[1]))  # local metric length on S^2
            if length > max_step:
                step *= max_step / length
            np_, nt = float(np.clip(p + step[0], *pan_limits)), float(np.clip(t + step[1], *tilt_limits))
            moved = float(angular_distance(p, t, np_, nt))
            p, t = np_, nt
            path.append((p, t))
            if moved < tol:
                reason = "step"
                break
        return AscentResult(p, t, float(self.value(p, t)), len(path) - 1, reason, np.array(path))
