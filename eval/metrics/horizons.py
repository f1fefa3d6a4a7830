"""The two time conventions for "metric at 1 / 2 / 3 s" that the planning literature mixes up.

Given a per-step quantity e_1..e_T (an L2 error, a 0/1 collision flag) at dt = 0.5 s:
- ST-P3 / VAD: the value "at t" is the mean of e_1..e_n over every waypoint up to t (n = t / dt);
- UniAD: the value "at t" is e_n, the waypoint at t alone.
Names carry the convention: `<metric>_stp3_<t>s`, `<metric>_uniad_<t>s`.
"""

from __future__ import annotations

import numpy as np

from vad.conventions import DT, METRIC_HORIZONS_S

CONVENTIONS = ("stp3", "uniad")


def horizon_steps(horizons_s: tuple[float, ...] = METRIC_HORIZONS_S, dt: float = DT) -> list[int]:
    """Number of waypoints up to each horizon, e.g. (1, 2, 3) s at 0.5 s -> [2, 4, 6]."""
    steps = [int(round(h / dt)) for h in horizons_s]
    for h, n in zip(horizons_s, steps, strict=True):
        if n < 1 or abs(n * dt - h) > 1e-6:
            raise ValueError(f"horizon {h} s is not a whole number of {dt} s steps")
    return steps


def at_horizons(
    per_step: np.ndarray, name: str, horizons_s: tuple[float, ...] = METRIC_HORIZONS_S, dt: float = DT
) -> dict[str, float]:
    """{f"{name}_stp3_{t}s", f"{name}_uniad_{t}s"} from one sample's per-step values (T,) (NaN = invalid).

    A horizon whose steps include a NaN is NaN in both conventions (the sample does not count there).
    """
    e = np.asarray(per_step, dtype=np.float64)
    out: dict[str, float] = {}
    for h, n in zip(horizons_s, horizon_steps(horizons_s, dt), strict=True):
        if n > len(e):
            raise ValueError(f"{name}: horizon {h} s needs {n} steps, the plan has {len(e)}")
        window = e[:n]
        bad = bool(np.isnan(window).any())
        label = f"{h:g}s"
        out[f"{name}_stp3_{label}"] = float("nan") if bad else float(window.mean())
        out[f"{name}_uniad_{label}"] = float("nan") if bad else float(window[-1])
    return out
