"""The CARLA leaderboard's driving score of an episode: route completion x product of infraction penalties.

CARLA leaderboard (leaderboard.carla.org, "Evaluation and metrics"): driving score = R_i * P_i, with route
completion R_i the percentage of the route driven and the infraction penalty P_i = prod_j (p_j)^(#j), with
the coefficients collision with a pedestrian 0.50, with a vehicle 0.60, with static layout 0.65, running a
red light 0.70, running a stop sign 0.80 (also scenario timeout 0.70, failing the minimum speed 0.70, not
yielding to an emergency vehicle 0.70). Off-road driving is not a penalty there: the share of the route
driven off-road does not count toward the route completion. The synthetic world has no traffic lights, so
the red-light coefficient is given to the nearest traffic-rule infraction it has: crossing the road divider
into the oncoming lanes ("red line"; a choice of this project, not CARLA's).

Route completion here: the ego's progress along its route over the episode divided by the progress the
world's own IDM expert makes in the same time on the same scene (capped at 1), minus the off-road share.
"""

from __future__ import annotations

from collections import Counter

PENALTY = {"pedestrian": 0.50, "vehicle": 0.60, "static": 0.65, "red_line": 0.70}


def driving_score(route_completion: float, collision_classes: list[str], red_lines: int) -> tuple[float, float]:
    """(driving score, infraction penalty), both in [0, 1]."""
    counts = Counter(collision_classes)
    penalty = 1.0
    for cls, n in counts.items():
        if cls not in PENALTY:
            raise ValueError(f"unknown collision class {cls!r}; valid: pedestrian, vehicle, static")
        penalty *= PENALTY[cls] ** n
    penalty *= PENALTY["red_line"] ** red_lines
    return route_completion * penalty, penalty


def route_completion(progress: float, reference: float, offroad_distance: float, driven: float) -> float:
    """[0, 1]: progress [m] over the expert's reference progress [m], less the off-road share: the distance
    driven off-road [m] over the whole distance driven [m] (not the route progress, which stops off the route)."""
    if reference <= 1e-6:
        return 1.0
    rc = min(max(progress, 0.0) / reference, 1.0)
    off = min(max(offroad_distance, 0.0) / driven, 1.0) if driven > 0 else 0.0
    return rc * (1.0 - off)
