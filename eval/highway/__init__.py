"""The optional highway-env benchmark (`vad bench highway`): a planner + the safety filter driving highway-v0
and intersection-v0 with continuous actions through a trajectory-tracking controller (extra `sim`)."""
