"""VAD's losses: Hungarian-matched detection and map losses, motion, imitation and the three planning
constraints, gathered by `vad.losses.criterion.Criterion` (`build_criterion`)."""
