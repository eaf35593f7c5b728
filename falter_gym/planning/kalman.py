"""Kalman smoothing of the 2D target position found by the spiral scan (thesis ch. 6.1).

Model (random walk, no control input, per image axis)::

    x_k = x_{k-1} + w_k,   w_k ~ N(0, process_var)      (predict)
    z_k = x_k + v_k,       v_k ~ N(0, sensor_var)       (update)

Mapping of the thesis's names onto the textbook (filterpy) ones: the thesis calls its tunable knob the
*sensor variance Q*, "the uncertainty in the sensor readings"; that is the textbook **measurement noise
covariance R** (filterpy's ``R``), here ``sensor_var`` [px^2]. The thesis's *control variance R* belongs
to a control input, which the Kinect does not have, and is dropped. The textbook **process noise Q**
(filterpy's ``Q``) is ``process_var`` [px^2 per frame]; it is what lets the filter keep following a
moving target, and is kept fixed while the thesis's Q is tuned.

Semantics as in the thesis: ``sensor_var = 0`` gives gain 1, so the output equals the measurement (no
filter); a larger ``sensor_var`` gives a smaller steady-state gain ``K = P/(P + sensor_var)`` with
``P = (q + sqrt(q**2 + 4 q sensor_var)) / 2``, ``q = process_var``, i.e. slower
convergence and smoother frame-to-frame transitions (time constant ~ ``sqrt(sensor_var / q)`` frames).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_PROCESS_VAR = 1.0
"""Default textbook process noise of the random walk [px^2 per frame]."""
DEFAULT_INITIAL_VAR = 1e6
"""Default initial state variance [px^2]: effectively 'unknown', so the first update adopts z."""


@dataclass(frozen=True)
class KalmanState:
    """Filter belief: mean ``x`` ``(2,)`` [px] and covariance ``P`` ``(2, 2)`` [px^2]. Never mutated."""

    x: np.ndarray
    P: np.ndarray


def init_state(position: np.ndarray, var: float = DEFAULT_INITIAL_VAR) -> KalmanState:
    """Belief centred at ``position`` ``(x, y)`` [px] with isotropic variance ``var`` [px^2]."""
    x = np.asarray(position, dtype=float).reshape(2).copy()
    return KalmanState(x=x, P=np.eye(2) * float(var))


def predict(state: KalmanState, process_var: float = DEFAULT_PROCESS_VAR) -> KalmanState:
    """Random-walk prediction: the mean stays, the covariance grows by ``process_var`` [px^2] (textbook Q)."""
    if process_var < 0:
        raise ValueError(f"process_var must be >= 0, got {process_var}")
    return KalmanState(x=state.x.copy(), P=state.P + np.eye(2) * float(process_var))


def update(state: KalmanState, measurement: np.ndarray, sensor_var: float) -> KalmanState:
    """Measurement update with the thesis's sensor variance Q = textbook R, ``sensor_var`` [px^2].

    ``sensor_var = 0`` returns the measurement exactly (gain 1), also when the prior covariance is zero.
    Uses the Joseph form so the covariance stays symmetric positive semi-definite.

    Args:
        state: prior belief.
        measurement: ``(x, y)`` measured target [px].
        sensor_var: measurement noise variance [px^2], >= 0.

    Returns:
        The posterior belief.
    """
    if sensor_var < 0:
        raise ValueError(f"sensor_var must be >= 0, got {sensor_var}")
    z = np.asarray(measurement, dtype=float).reshape(2)
    eye = np.eye(2)
    if sensor_var == 0:
        return KalmanState(x=z.copy(), P=np.zeros((2, 2)))
    r = eye * float(sensor_var)
    gain = state.P @ np.linalg.inv(state.P + r)
    x = state.x + gain @ (z - state.x)
    a = eye - gain
    p = a @ state.P @ a.T + gain @ r @ gain.T
    return KalmanState(x=x, P=0.5 * (p + p.T))


def filter_step(
    state: KalmanState | None,
    measurement: np.ndarray | None,
    sensor_var: float,
    process_var: float = DEFAULT_PROCESS_VAR,
) -> KalmanState | None:
    """One frame: predict, then update with ``measurement`` if there is one.

    A ``None`` state is initialised from the first measurement; a ``None`` measurement (no safe area
    found this frame) only predicts. Returns ``None`` while neither has been seen.
    """
    if state is None:
        return None if measurement is None else init_state(measurement, 0.0 if sensor_var == 0 else sensor_var)
    prior = predict(state, process_var)
    return prior if measurement is None else update(prior, measurement, sensor_var)


def filter_track(measurements: np.ndarray, sensor_var: float, process_var: float = DEFAULT_PROCESS_VAR) -> np.ndarray:
    """Filter a whole sequence of ``(N, 2)`` measurements [px]; returns the ``(N, 2)`` posterior means [px].

    Rows with NaN count as missing measurements (predict only).
    """
    z = np.asarray(measurements, dtype=float).reshape(-1, 2)
    out = np.full_like(z, np.nan)
    state: KalmanState | None = None
    for i, zi in enumerate(z):
        state = filter_step(state, None if np.isnan(zi).any() else zi, sensor_var, process_var)
        if state is not None:
            out[i] = state.x
    return out
