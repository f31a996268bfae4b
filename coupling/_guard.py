"""The run-time guard: no silent NaN, no shape finer than the discretisation resolves.

The time loop asks the guard about every stage it computes and every output frame
before it is reported:

- a state or a frame that turns non-finite, or a frame whose rotation loses its
  orthonormality beyond round-off (``|R^T R - I| > ORTHO_TOL``), stops the run with a
  :class:`~coupling.SimulationError` naming the time, the quantity and the likely
  cause;
- a segment that turns more than ``MAX_TURN`` (``|u| gamma h``), or a step that turns
  the stem more than ``MAX_TURN`` (``sum |d uhat| gamma h``), is beyond what the
  schemes resolve: a :class:`ResolutionWarning` naming the fix ("increase rod.nodes",
  "reduce time.dt"), once per kind and run, or with ``time.strict = true`` a stop.

The tolerances and their reasons are in :mod:`coupling._limits`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ._errors import SimulationError
from ._limits import MAX_TURN, ORTHO_TOL
from ._stimulus_specs import Nutation, Phototropism

__all__ = ["ResolutionWarning", "RunGuard", "signal_speeds"]


class ResolutionWarning(UserWarning):
    """A step or a segment beyond what the schemes resolve (the message names the fix)."""


def _row_norms(a: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of ``a`` ``(n, k)``: ``sqrt(sum a^2)`` as the compiled
    loop computes them, rows scaled by their largest entry first only where a square
    overflows (the underflow of squares below 1e-154 is immaterial to a turn of 0.5 rad)."""
    out = np.sqrt(np.einsum("ij,ij->i", a, a))
    bad = ~np.isfinite(out)
    if bad.any():
        m = np.max(np.abs(a[bad]), axis=1)
        out[bad] = m * np.linalg.norm(a[bad] / np.where(m > 0, m, 1.0)[:, None], axis=1)
    return out


class RunGuard:
    """Watches one run (see the module docstring).

    Parameters
    ----------
    S
        Material grid ``(n,)`` (uniform).
    strict
        Stop at the first resolution problem instead of warning.

    Attributes
    ----------
    warnings
        The resolution warnings issued so far (one line each).
    """

    def __init__(self, S: np.ndarray, strict: bool = False):
        self.n = S.size
        self.h = float(S[1] - S[0])
        # trapezoid weights of sum |d uhat| gamma h
        self.w = np.full(S.size, self.h)
        self.w[[0, -1]] *= 0.5
        self.strict = strict
        self.warnings: list[str] = []
        self._warned: set[str] = set()
        self.segment_turn = 0.0  # the largest seen, for the likely cause of a stop
        self.step_turn = 0.0

    # -- resolution ----------------------------------------------------------------------

    def step(self, t: float, dt: float, u: np.ndarray, gamma: np.ndarray,
             uhat_old: np.ndarray, uhat_new: np.ndarray) -> None:
        """A step from ``t`` of length ``dt``: ``u``, ``gamma`` at ``t`` ``(n, 3)``,
        ``(n,)``; intrinsic curvature before and after ``(n, 3)``."""
        with np.errstate(all="ignore"):  # an overflow here is the state check's to report
            g = np.abs(gamma)
            seg = float(np.max(_row_norms(u) * g)) * self.h
            turn = float(np.sum(self.w * g * _row_norms(uhat_new - uhat_old)))
        self.note(t, dt, seg, turn)

    def note(self, t: float, dt: float, seg: float, turn: float) -> None:
        """A step from ``t`` of length ``dt`` whose largest segment turn ``seg`` and step
        turn ``turn`` were computed elsewhere (:meth:`step`; the compiled time loop)."""
        self.segment_turn = max(self.segment_turn, seg)
        self.step_turn = max(self.step_turn, turn)
        problems = []
        if seg > MAX_TURN and "space" not in self._warned:
            need = math.ceil((self.n - 1) * seg / MAX_TURN * (1 - 1e-12)) + 1
            problems.append(("space", f"a segment turns by {seg:.3g} rad (|u| gamma h), more "
                                      f"than the {MAX_TURN} rad the rod's nodes resolve: "
                                      f"increase rod.nodes (to >= {need})"))
        if turn > MAX_TURN and "time" not in self._warned:
            problems.append(("time", f"one step turns the stem by {turn:.3g} rad "
                                     f"(sum |d uhat| gamma h), more than the {MAX_TURN} rad "
                                     f"the time scheme resolves: reduce time.dt (to <= "
                                     f"{dt * MAX_TURN / turn:.3g})"))
        self._report(t, problems)

    def signals(self, dt: float, speeds) -> None:
        """Before the first step: each time-varying signal of ``speeds`` (``(what,
        angular speed)``, :func:`signal_speeds`) is sampled once a stage, so one turning
        more than ``MAX_TURN`` rad a step is aliased (fem mode: the source section's
        profile, carried along the stem as sampled; the closed form: its rates)."""
        for what, w in speeds:
            turn = w * dt
            if turn > MAX_TURN and "signal" not in self._warned:
                self._report(0.0, [("signal", f"{what} turns by {turn:.3g} rad a step, more "
                                              f"than the {MAX_TURN} rad the time scheme "
                                              f"resolves: reduce time.dt (to <= "
                                              f"{MAX_TURN / w:.3g})")])

    def _report(self, t: float, problems: list) -> None:
        """Warn once per kind (or stop, ``strict``) about ``problems``, ``(kind, text)``."""
        if not problems:
            return
        msg = f"at t = {t:.6g}, " + "; and ".join(p for _, p in problems)
        if self.strict:
            raise SimulationError(f"{msg} (time.strict = true)")
        self._warned.update(k for k, _ in problems)
        self.warnings.append(msg)
        warnings.warn(ResolutionWarning(msg), stacklevel=4)

    # -- finiteness and frames -----------------------------------------------------------

    def cause(self) -> str:
        """The likely cause of a state gone non-finite, from what the run has seen."""
        causes = []
        if self.step_turn > MAX_TURN:
            causes.append(f"steps turned the stem by up to {self.step_turn:.3g} rad: "
                          "reduce time.dt")
        if self.segment_turn > MAX_TURN:
            causes.append(f"segments turned by up to {self.segment_turn:.3g} rad: increase "
                          "rod.nodes")
        if not causes:
            return ("likely cause: a value of the scenario (a rate, a length, a load) too "
                    "large for the computation")
        return "likely cause: " + "; ".join(causes)

    def state(self, t: float, y: dict[str, np.ndarray], what: str = "state") -> None:
        """Stop if any array of the state ``y`` at ``t`` is not finite."""
        for key, v in y.items():
            if not np.all(np.isfinite(v)):
                raise SimulationError(f"the {what} ({_NAMES.get(key, key)}) became "
                                      f"non-finite at t = {t:.6g}; {self.cause()}")

    def frame(self, frame) -> None:
        """Stop before an output frame is reported if anything in it is not finite or a
        rotation is not orthonormal to :data:`~coupling._limits.ORTHO_TOL`."""
        sh = frame.shape
        arrays = {"centreline r": sh.r, "arc length s": sh.s, "frames d1, d2, d3": sh.R,
                  "curvature u": frame.u, "intrinsic curvature uhat": frame.uhat,
                  "stretch gamma": frame.gamma, "Frenet curvature kappa": frame.kappa,
                  "Frenet torsion tau": frame.tau}
        m = frame.metrics
        arrays.update({f"metric {k}": np.asarray(getattr(m, k)) for k in
                       ("length", "alignment", "curvature", "torsion")})
        for name, v in arrays.items():
            if not np.all(np.isfinite(v)):
                raise SimulationError(f"the {name} became non-finite at t = {frame.t:.6g}; "
                                      f"{self.cause()}")
        R = sh.R
        with np.errstate(all="ignore"):
            err = float(np.max(np.abs(np.einsum("nki,nkj->nij", R, R) - np.eye(3))))
        if err > ORTHO_TOL:
            raise SimulationError(f"the frames lost orthonormality at t = {frame.t:.6g} "
                                  f"(|R^T R - I| = {err:.3g} > {ORTHO_TOL:g}); "
                                  f"{self.cause()}")


_NAMES = {"uhat": "intrinsic curvature uhat", "B": "growth field coefficients",
          "gamma": "stretch gamma"}


def signal_speeds(sc) -> list[tuple[str, float]]:
    """The time-varying signals of ``sc``'s stimuli and their largest angular speeds: an
    oscillator's phase ``theta' = omega + alpha omega_hat cos(omega_hat t)`` (SI Eqs.
    43-44) and a moving or cycling light's ``omega``."""
    out = []
    for i, st in enumerate(sc.stimulus):
        if isinstance(st, Nutation):
            out.append((f"the oscillator of stimulus.{i} (omega + |alpha omega_hat|)",
                        abs(st.omega) + abs(st.alpha * st.omega_hat)))
        elif isinstance(st, Phototropism) and st.light.omega is not None:
            out.append((f"the light of stimulus.{i} (light.omega)", abs(st.light.omega)))
    return out
