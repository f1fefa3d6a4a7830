"""Closed-loop driving in the synthetic world (`vad sim`): a kinematic-bicycle ego tracking replanned plans.

The ego is driven at 10 Hz by `vad.sim.bicycle` through `vad.sim.tracker` (pure pursuit + speed P control)
on the current plan, replanned at 2 Hz by a planner of `vad.sim.planners`, optionally passed through the
safety filter; the other agents are the synthetic world's own (vad.synth.simulate) and react to the ego's
real pose. `vad.sim.episode.run_episode` runs one seeded episode and scores it (vad.sim.score).
"""
