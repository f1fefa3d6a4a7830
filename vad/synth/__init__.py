"""The synthetic driving world: road maps, traffic with hazards, and a nuScenes-format writer (`vad data synth`).

Entry point: `vad.synth.generate.generate_dataset`. Files and truth format: docs/synthetic_world.md.
"""
